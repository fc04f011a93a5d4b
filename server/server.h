// The voxelizer server, startable in-process (tests) or from main: the worker pool, admission,
// the service, health and reflection on one gRPC server.
//
// Shutdown order (the same for SIGTERM and for tests): health NOT_SERVING and new Voxelize
// calls refused UNAVAILABLE; in-flight calls get until the deadline to finish, then are
// cancelled (their jobs stop between passes); gRPC shuts down once every call is done; last
// the workers are joined, each destroying its GPU context on its own thread.
#pragma once

#include <chrono>
#include <memory>
#include <mutex>

#include <grpcpp/grpcpp.h>

#include "common/status.h"
#include "gpu/context_pool.h"
#include "server/bearer_tokens.h"
#include "server/call_registry.h"
#include "server/decode_executor.h"
#include "server/job_queue.h"
#include "server/metrics.h"
#include "server/outcome_counters.h"
#include "server/server_config.h"
#include "server/service.h"
#include "server/upload_watchdog.h"

namespace voxel::server {

// Seams for tests; a production server leaves them empty.
struct ServerHooks {
  // Replaces CreateBackend(config.backend) for every worker (see ContextPoolOptions).
  gpu::BackendMaker make_backend;
  size_t chunk_bytes = 0;  // VoxelRuns payload per message; 0 = kDefaultChunkBytes
};

class Server {
 public:
  // Builds the pool (UNAVAILABLE when no worker gets a backend), binds config.listen
  // (UNAVAILABLE when it cannot) and starts serving, health SERVING.
  static StatusOr<std::unique_ptr<Server>> Start(const ServerConfig& config,
                                                 ServerHooks hooks = {});
  ~Server();  // Shutdown(now + 1 s) unless done already
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  int port() const { return port_; }
  int metrics_port() const { return metrics_ ? metrics_->port() : 0; }  // 0: no metrics
  // Drains and stops (see above); returns when all is stopped. Later calls do nothing.
  void Shutdown(std::chrono::steady_clock::time_point deadline);

 private:
  Server() = default;
  void SetServing(bool serving);

  int port_ = 0;
  // Declared in the order of construction; destroyed in reverse, the gRPC server first.
  OutcomeCounters outcomes_;       // Voxelize
  OutcomeCounters info_outcomes_;  // GetServerInfo
  std::unique_ptr<BearerTokens> tokens_;
  CallRegistry calls_;
  std::unique_ptr<JobQueue> queue_;
  std::unique_ptr<UploadWatchdog> uploads_;
  std::unique_ptr<DecodeExecutor> decoders_;  // before grpc_server_: calls use it until its end
  std::unique_ptr<gpu::ContextPool> pool_;
  std::unique_ptr<ServerMetrics> metrics_;  // after the sources it reads, so destroyed first
  std::unique_ptr<VoxelizerService> service_;
  std::unique_ptr<grpc::Server> grpc_server_;
  std::mutex shutdown_mutex_;
  bool stopped_ = false;  // guarded by shutdown_mutex_
};

}  // namespace voxel::server
