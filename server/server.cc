#include "server/server.h"

#include <algorithm>
#include <thread>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include "server/server_credentials.h"
#include "server/slab_chunker.h"
#include "server/worker_warmup.h"

#ifndef VOXEL_VERSION
#define VOXEL_VERSION "unknown"
#endif

namespace voxel::server {
namespace {

// The service's own name in the health service, besides the server-wide "".
constexpr char kServiceName[] = "voxelizer.v1.Voxelizer";

}  // namespace

StatusOr<std::unique_ptr<Server>> Server::Start(const ServerConfig& config, ServerHooks hooks) {
  std::unique_ptr<Server> server(new Server());
  // Files first: a wrong path should not wait for the GPU contexts to be built.
  ASSIGN_OR_RETURN(std::shared_ptr<grpc::ServerCredentials> credentials,
                   MakeServerCredentials(config.tls));
  if (!config.auth_token_file.empty()) {
    ASSIGN_OR_RETURN(server->tokens_, BearerTokens::Load(config.auth_token_file));
  }

  // What each worker may keep between jobs (warm buffers), set aside from the budget: up to
  // kWorkerKeptBytes each, and never more than a quarter of the budget over all workers.
  const uint64_t kept_per_worker =
      std::min(gpu::kWorkerKeptBytes, config.memory_budget_bytes / (4 * std::max<size_t>(1, config.workers)));
  const unsigned cpu_threads = config.backend.cpu_threads != 0
                                   ? unsigned(config.backend.cpu_threads)
                                   : std::max(1u, std::thread::hardware_concurrency());

  gpu::ContextPoolOptions pool_options;
  pool_options.workers = config.workers;
  pool_options.backend = config.backend;
  const bool own_backends = !hooks.make_backend;
  pool_options.make_backend = std::move(hooks.make_backend);
  WarmupOptions warmup;
  warmup.resolution = std::min(config.warmup_resolution, config.max_resolution);
  warmup.keep_bytes = kept_per_worker;
  warmup.cpu_sweep = config.backend.cpu_sweep;
  warmup.cpu_threads = cpu_threads;
  pool_options.warm_up = MakeWorkerWarmup(warmup);
  ASSIGN_OR_RETURN(server->pool_, gpu::ContextPool::Create(pool_options));
  std::string devices;
  for (const std::string& renderer : server->pool_->Renderers())
    devices += (devices.empty() ? "" : "; ") + renderer;
  spdlog::info("{} workers: {}", server->pool_->workers(), devices);

  AdmissionLimits admission;
  admission.queue_capacity = config.queue_capacity;
  admission.workers = config.workers;
  admission.memory_budget_bytes = config.memory_budget_bytes;
  admission.kept_bytes = kept_per_worker * config.workers;
  server->queue_ = std::make_unique<JobQueue>(admission);
  server->uploads_ = std::make_unique<UploadWatchdog>(config.upload_idle_timeout);
  server->decoders_ = std::make_unique<DecodeExecutor>(config.decode_threads, config.decode_queue);
  if (!config.metrics_listen.empty()) {
    ASSIGN_OR_RETURN(server->metrics_, ServerMetrics::Start(config.metrics_listen, &server->outcomes_, &server->info_outcomes_,
                                                            server->queue_.get(), server->pool_.get()));
    spdlog::info("metrics on http://{}/metrics (port {})", config.metrics_listen, server->metrics_->port());
  }

  ServiceState state;
  state.request_limits.max_resolution = config.max_resolution;
  state.request_limits.max_voxels = config.max_voxels;
  state.mesh_limits.max_triangles = config.max_triangles;
  state.max_upload_bytes = config.max_upload_bytes;
  state.stream_limits.chunk_bytes = hooks.chunk_bytes ? hooks.chunk_bytes : kDefaultChunkBytes;
  state.stream_limits.buffer_bytes = config.reply_buffer_bytes;
  state.stream_limits.stall_timeout = config.reply_stall_timeout;
  state.max_call_time = config.max_call_time;
  state.worker_kept_bytes = kept_per_worker;
  // The sweep's model only where every worker runs our own CPU backend with its sweep.
  const std::vector<std::string> renderers = server->pool_->Renderers();
  state.engine_memory.sweep =
      own_backends && config.backend.cpu_sweep &&
      std::all_of(renderers.begin(), renderers.end(), [](const std::string& r) { return r == "cpu"; });
  state.engine_memory.threads = cpu_threads;
  state.pool = server->pool_.get();
  state.queue = server->queue_.get();
  state.calls = &server->calls_;
  state.uploads = server->uploads_.get();
  state.decoders = server->decoders_.get();
  state.outcomes = &server->outcomes_;
  state.info_outcomes = &server->info_outcomes_;
  state.tokens = server->tokens_.get();
  state.metrics = server->metrics_.get();
  state.started = std::chrono::steady_clock::now();
  ServerIdentity identity;
  identity.version = VOXEL_VERSION;
  identity.queue_capacity = config.queue_capacity;
  identity.memory_budget_bytes = config.memory_budget_bytes;
  server->service_ = std::make_unique<VoxelizerService>(state, identity);

  // Both are process-wide switches read by the builder; setting them again is harmless.
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  // gRPC sets SO_REUSEPORT by default, which would let a second server silently share a fixed
  // port with this one.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.AddListeningPort(config.listen, credentials, &server->port_);
  builder.RegisterService(server->service_.get());
  server->grpc_server_ = builder.BuildAndStart();
  if (!server->grpc_server_ || server->port_ == 0)
    return Unavailable("cannot listen on " + config.listen +
                       (config.tls.enabled() ? " (or the TLS certificate and key do not match)" : ""));
  server->SetServing(true);
  spdlog::info("voxelizer-server {} serving on {} (port {}), {}{}", VOXEL_VERSION, config.listen,
               server->port_,
               config.tls.client_ca.empty() ? (config.tls.enabled() ? "TLS" : "plaintext")
                                            : "mutual TLS",
               server->tokens_ ? ", bearer tokens required" : "");
  // Allowed for a TLS-terminating proxy or mesh in front, but worth saying: anyone on the path
  // can read the tokens otherwise.
  if (server->tokens_ && !config.tls.enabled())
    spdlog::warn("bearer tokens over plaintext: they travel in the clear unless a proxy in front "
                 "terminates TLS (--tls-cert/--tls-key)");
  return server;
}

// A second's grace: calls that have just answered their client may still be on their way to
// OnDone.
Server::~Server() { Shutdown(std::chrono::steady_clock::now() + std::chrono::seconds(1)); }

void Server::SetServing(bool serving) {
  grpc::HealthCheckServiceInterface* health = grpc_server_->GetHealthCheckService();
  if (health == nullptr) return;
  health->SetServingStatus(serving);  // every service, "" included
  health->SetServingStatus(kServiceName, serving);
}

void Server::Shutdown(std::chrono::steady_clock::time_point deadline) {
  std::lock_guard<std::mutex> lock(shutdown_mutex_);
  if (stopped_) return;
  stopped_ = true;
  if (grpc_server_) {
    calls_.StartDraining();
    SetServing(false);
    const size_t active = calls_.active();
    if (active > 0) spdlog::info("draining: {} calls in flight", active);
    const bool idle = calls_.WaitIdle(deadline);
    if (!idle) {
      spdlog::warn("drain timeout: cancelling {} calls still in flight", calls_.active());
      calls_.CancelAll();
    }
    // Idle: every call has finished, but its last messages and status may still sit in the
    // transport; a moment's grace lets gRPC flush them and close the connections cleanly (with
    // no grace a client could see its finished call end in "connection reset"). Otherwise the
    // deadline has passed, and gRPC cancels the remaining calls at once. Either way it returns
    // when every call's OnDone has run.
    grpc_server_->Shutdown(std::chrono::system_clock::now() +
                           (idle ? std::chrono::seconds(1) : std::chrono::seconds(0)));
    grpc_server_->Wait();
  }
  // The metrics exposer reads the pool and the queue on its own thread: it stops first.
  metrics_.reset();
  pool_.reset();  // joins the workers; each destroys its context on its own thread
  spdlog::info("server stopped");
}

}  // namespace voxel::server
