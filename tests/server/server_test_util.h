// Shared helpers for server tests: Draco encoding of test meshes, an in-process server on
// 127.0.0.1 with a client, the engine's own answer for a request, and a backend that holds its
// jobs until the test lets them go (for queue, deadline and drain tests).
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "client/lib/voxelizer_client.h"
#include "common/bit_volume.h"
#include "io/draco_decoding.h"
#include "io/draco_encoding.h"
#include "common/grid.h"
#include "common/mesh.h"
#include "tests/support/shapes.h"
#include "gpu/cpu/cpu_slice_backend.h"
#include "tests/common/draco_test_util.h"
#include "gpu/slice_backend.h"
#include "gpu/voxelizer.h"
#include "server/logging.h"
#include "server/server.h"
#include "voxelizer/v1/voxelizer.grpc.pb.h"

namespace voxel::server::testing {

namespace v1 = ::voxelizer::v1;
using namespace std::chrono_literals;

// Deadlines of calls that do real work stretch under ThreadSanitizer, which runs them ~20x
// slower; liveness bounds (Eventually, gates) stay as they are.
#if defined(__SANITIZE_THREAD__)
constexpr int kSlowdown = 20;
#else
constexpr int kSlowdown = 1;
#endif

// How Draco stores the mesh. Sequential and unquantized keeps every float exactly, and big.
using DracoEncoding = io::DracoEncodeOptions;

inline std::string EncodeDraco(const Mesh& mesh, const DracoEncoding& how = {}) {
  StatusOr<std::string> bytes = io::EncodeDracoMesh(mesh, how);
  return bytes.ok() ? std::move(bytes).value() : std::string();
}

using voxel::testing::EncodePointCloud;
using voxel::testing::EncodeTriangleWithPositionType;

inline v1::VoxelizeOptions Resolution(uint32_t resolution) {
  v1::VoxelizeOptions options;
  options.set_resolution(resolution);
  return options;
}

// What the engine itself answers for these Draco bytes and options, on the CPU backend.
inline BitVolume EngineVolume(const std::string& draco, const v1::VoxelizeOptions& options) {
  StatusOr<Mesh> mesh = io::DecodeDracoMesh(reinterpret_cast<const uint8_t*>(draco.data()), draco.size());
  EXPECT_TRUE(mesh.ok()) << mesh.status().ToString();
  if (!mesh.ok()) return {};
  GridOptions grid_options;
  grid_options.resolution = options.resolution();
  grid_options.voxel_size = options.voxel_size();
  grid_options.padding = options.padding();
  grid_options.cubic = options.cubic();
  StatusOr<Grid> grid = FitGrid(TriangleBounds(mesh.value()), grid_options);
  EXPECT_TRUE(grid.ok()) << grid.status().ToString();
  if (!grid.ok()) return {};
  gpu::VoxelizeOptions engine;
  engine.mode = gpu::Mode(int(options.mode()));
  engine.method = gpu::Method(int(options.method()));
  gpu::Voxelizer voxelizer(std::make_unique<gpu::CpuSliceBackend>(2));
  StatusOr<gpu::VoxelizeResult> result =
      voxelizer.Voxelize(mesh.value(), grid.value(), engine, gpu::CancelToken());
  EXPECT_TRUE(result.ok()) << result.status().ToString();
  if (!result.ok()) return {};
  return std::move(result).value().volume;
}

// Opens when the test says so; counts the jobs that reached it and those cancelled there.
struct Gate {
  std::mutex mutex;
  std::condition_variable changed;
  bool open = false;
  int begun = 0;
  int stopped = 0;  // jobs that left the gate through their token (deadline or cancel)

  void Open() {
    std::lock_guard<std::mutex> lock(mutex);
    open = true;
    changed.notify_all();
  }
  int Begun() {
    std::lock_guard<std::mutex> lock(mutex);
    return begun;
  }
  // True when at least `n` jobs have begun within `timeout`.
  bool WaitBegun(int n, std::chrono::milliseconds timeout = 20s) {
    std::unique_lock<std::mutex> lock(mutex);
    return changed.wait_for(lock, timeout, [&] { return begun >= n; });
  }
  bool WaitStopped(int n, std::chrono::milliseconds timeout = 20s) {
    std::unique_lock<std::mutex> lock(mutex);
    return changed.wait_for(lock, timeout, [&] { return stopped >= n; });
  }
};

// The CPU backend, whose first pass of every job waits at the gate (polling the job's token,
// as a long real pass would be stopped between passes) until the gate opens.
class GatedBackend final : public gpu::SliceBackend {
 public:
  explicit GatedBackend(std::shared_ptr<Gate> gate) : gate_(std::move(gate)) {}
  std::string Name() const override { return "gated cpu"; }
  Status Begin(const gpu::PreparedMesh& mesh, const Grid& grid, const gpu::PassPlan& plan) override {
    waited_ = false;
    {
      std::lock_guard<std::mutex> lock(gate_->mutex);
      ++gate_->begun;
      gate_->changed.notify_all();
    }
    return inner_.Begin(mesh, grid, plan);
  }
  Status RenderPass(int axis, uint32_t pass, const gpu::PassOutput& out, uint32_t* draws,
                    const gpu::CancelToken& cancel) override {
    if (!waited_) {
      waited_ = true;
      std::unique_lock<std::mutex> lock(gate_->mutex);
      while (!gate_->open) {
        if (Status s = cancel.Check(); !s.ok()) {
          ++gate_->stopped;
          gate_->changed.notify_all();
          return s;
        }
        gate_->changed.wait_for(lock, 2ms);
      }
    }
    return inner_.RenderPass(axis, pass, out, draws, cancel);
  }
  Status RenderSurface(BitVolume* surface, const gpu::CancelToken& cancel) override {
    return inner_.RenderSurface(surface, cancel);
  }

 private:
  std::shared_ptr<Gate> gate_;
  gpu::CpuSliceBackend inner_{1};
  bool waited_ = false;
};

inline ServerHooks GatedHooks(std::shared_ptr<Gate> gate) {
  ServerHooks hooks;
  hooks.make_backend = [gate]() -> StatusOr<std::unique_ptr<gpu::SliceBackend>> {
    return std::unique_ptr<gpu::SliceBackend>(std::make_unique<GatedBackend>(gate));
  };
  return hooks;
}

// In-process server on 127.0.0.1 port 0, CPU backend, quiet logs.
inline ServerConfig TestConfig(size_t workers = 2, size_t queue_capacity = 16) {
  static std::once_flag quiet;
  std::call_once(quiet, [] { (void)ConfigureLogging("warn", LogFormat::kText); });
  ServerConfig config;
  config.listen = "127.0.0.1:0";
  config.workers = workers;
  config.queue_capacity = queue_capacity;
  config.backend.kind = gpu::BackendKind::kCpu;
  config.backend.cpu_threads = 1;
  // Tests start hundreds of servers; the warm-up has tests of its own (worker_warmup_test.cc).
  config.warmup_resolution = 0;
  return config;
}

struct TestServer {
  std::unique_ptr<Server> server;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<client::VoxelizerClient> client;
  std::unique_ptr<v1::Voxelizer::Stub> stub;

  std::string address() const { return "127.0.0.1:" + std::to_string(server->port()); }
  v1::ServerInfo Info() const {
    StatusOr<v1::ServerInfo> info = client->GetServerInfo(10s);
    EXPECT_TRUE(info.ok()) << info.status().ToString();
    return info.ok() ? info.value() : v1::ServerInfo();
  }
  uint64_t Outcome(const std::string& code) const {
    const v1::ServerInfo info = Info();
    auto it = info.outcomes().find(code);
    return it == info.outcomes().end() ? 0 : it->second;
  }
};

inline std::shared_ptr<grpc::Channel> Connect(int port) {
  grpc::ChannelArguments args;
  // Each test's channel is its own connection: a channel shared with an earlier test's
  // (stopped) server would start in backoff.
  args.SetInt("grpc.use_local_subchannel_pool", 1);
  return grpc::CreateCustomChannel("127.0.0.1:" + std::to_string(port),
                                   grpc::InsecureChannelCredentials(), args);
}

// Why a server of `config` cannot start (e.g. a GL backend without an EGL device), or "" when it
// can: started and stopped once, so that GL tests can skip with the reason.
inline std::string WhyServerCannotStart(const ServerConfig& config) {
  StatusOr<std::unique_ptr<Server>> probe = Server::Start(config);
  return probe.ok() ? std::string() : probe.status().ToString();
}

inline TestServer StartServer(const ServerConfig& config, ServerHooks hooks = {}) {
  TestServer t;
  StatusOr<std::unique_ptr<Server>> server = Server::Start(config, std::move(hooks));
  EXPECT_TRUE(server.ok()) << server.status().ToString();
  if (!server.ok()) return t;
  t.server = std::move(server).value();
  t.channel = Connect(t.server->port());
  t.client = std::make_unique<client::VoxelizerClient>(t.channel);
  t.stub = v1::Voxelizer::NewStub(t.channel);
  return t;
}

// A call running on another thread, for tests that need several in flight.
struct AsyncCall {
  std::thread thread;
  std::optional<StatusOr<client::RemoteResult>> result;
  void Join() {
    if (thread.joinable()) thread.join();
  }
  ~AsyncCall() { Join(); }
};

inline std::unique_ptr<AsyncCall> StartCall(const TestServer& t, const std::string& draco,
                                            const v1::VoxelizeOptions& options,
                                            std::chrono::milliseconds deadline = 0ms) {
  auto call = std::make_unique<AsyncCall>();
  AsyncCall* raw = call.get();
  const client::VoxelizerClient* client = t.client.get();
  call->thread = std::thread([raw, client, draco, options, deadline] {
    raw->result.emplace(client->Voxelize(draco, options, deadline));
  });
  return call;
}

// Polls `predicate` until it holds or `timeout` passes.
template <typename Predicate>
bool Eventually(Predicate predicate, std::chrono::milliseconds timeout = 20s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (predicate()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return predicate();
}

inline Mesh TestSphere() { return MakeUvSphere({0.1, -0.2, 0.3}, 1.0, 48, 24); }

}  // namespace voxel::server::testing
