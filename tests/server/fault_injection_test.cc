// Faults injected into the real in-process server, each followed to its end: the server keeps
// serving and every call gets an answer.
//  - A worker whose GPU context cannot be created at start: the server starts on the other
//    worker, serves the engine's results there, and the failed worker joins later.
//  - A context lost mid-job whose rebuild then fails twice: the job ends UNAVAILABLE, calls
//    during the outage are refused UNAVAILABLE at once instead of hanging, and once a rebuild
//    succeeds the same server serves the engine's results again.
//  - The same loss on the real GL backend: the rebuilt context gives the volume the first one
//    gave, and agrees with the CPU engine wherever no near-tie allows either answer.
//  - A `voxelize` process SIGKILLed while its job runs: the job stops through its token and the
//    single worker is free for the next call.
//  - A `voxelize` process SIGKILLed while the server streams its reply (stopped first, so the
//    stream is stuck mid-way for certain): the call ends, its memory reservation and slot are
//    given back, and the next call of the same size is admitted.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>

#include <algorithm>
#include <cerrno>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "gpu/backend_factory.h"
#include "server/job_queue.h"
#include "server/mesh_decoding.h"
#include "tests/gpu/context_pool_test_util.h"
#include "tests/server/metrics_scrape.h"
#include "tests/server/server_test_util.h"

extern char** environ;

namespace voxel::server::testing {
namespace {

constexpr char kInjectedBuildError[] = "injected: eglCreateContext failed";

using BackendOrError = StatusOr<std::unique_ptr<gpu::SliceBackend>>;

// Stands in for context creation on every worker. Builds are numbered from 1 across all
// workers; those in `fails` answer UNAVAILABLE. A worker that has failed once waits, in its
// next build that would succeed, until the test calls Release: the pool retries within
// milliseconds, and the outage must last until the test has looked at it.
class BuildScript {
 public:
  // Builds in `holds` also wait for Release, whether or not their worker has failed before.
  BuildScript(std::set<int> fails, std::function<BackendOrError()> make, std::set<int> holds = {})
      : fails_(std::move(fails)), make_(std::move(make)), holds_(std::move(holds)) {}

  static gpu::BackendMaker Maker(const std::shared_ptr<BuildScript>& script) {
    return [script] { return script->Build(); };
  }

  void Release() {
    std::lock_guard<std::mutex> lock(mutex_);
    released_ = true;
    changed_.notify_all();
  }
  // True when at least `n` builds have begun within `timeout`.
  bool WaitBuilds(int n, std::chrono::milliseconds timeout = 20s) {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, timeout, [&] { return builds_ >= n; });
  }
  int builds() {
    std::lock_guard<std::mutex> lock(mutex_);
    return builds_;
  }

 private:
  BackendOrError Build() {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      const int n = ++builds_;
      changed_.notify_all();
      if (fails_.count(n)) {
        failed_on_.insert(std::this_thread::get_id());
        return Unavailable(kInjectedBuildError);
      }
      // Bounded, so that a failed test still shuts its server down (the pool joins this thread).
      if (failed_on_.count(std::this_thread::get_id()) || holds_.count(n))
        changed_.wait_for(lock, 60s, [&] { return released_; });
    }
    return make_();
  }

  const std::set<int> fails_;
  const std::function<BackendOrError()> make_;
  const std::set<int> holds_;
  std::mutex mutex_;
  std::condition_variable changed_;
  int builds_ = 0;                         // guarded by mutex_
  std::set<std::thread::id> failed_on_;   // guarded by mutex_
  bool released_ = false;                  // guarded by mutex_
};

// CPU backends that fail UNAVAILABLE (a lost context) while `lose` counts down, counting the
// jobs they begin in `begun`.
std::function<BackendOrError()> FlakyCpuBackends(std::shared_ptr<std::atomic<int>> lose,
                                                 std::shared_ptr<std::atomic<int>> begun) {
  return [=]() -> BackendOrError {
    return std::unique_ptr<gpu::SliceBackend>(std::make_unique<gpu::testing::FlakyBackend>(
        std::make_unique<gpu::CpuSliceBackend>(1), lose, begun));
  };
}

// Declared after the server: lets a waiting build go before the server's shutdown joins it.
struct ReleaseOnExit {
  std::shared_ptr<BuildScript> script;
  ~ReleaseOnExit() { script->Release(); }
};

// A server of `workers` whose backends `script` builds, with metrics on a free port.
TestServer StartScriptedServer(size_t workers, const std::shared_ptr<BuildScript>& script) {
  ServerConfig config = TestConfig(workers);
  config.metrics_listen = "127.0.0.1:0";
  ServerHooks hooks;
  hooks.make_backend = BuildScript::Maker(script);
  return StartServer(config, hooks);
}

// While the test holds, every job waits in its first pass (polling its token) until the test
// lets go. A job seen waiting is one a worker runs, so the test can count working workers; the
// Gate of server_test_util.h opens only once, and this must hold again after a rebuild.
struct Hold {
  std::mutex mutex;
  std::condition_variable changed;
  bool holding = false;
  int waiting = 0;

  void Set(bool on) {
    std::lock_guard<std::mutex> lock(mutex);
    holding = on;
    changed.notify_all();
  }
  bool WaitWaiting(int n, std::chrono::milliseconds timeout = 20s) {
    std::unique_lock<std::mutex> lock(mutex);
    return changed.wait_for(lock, timeout, [&] { return waiting >= n; });
  }
};

class HeldBackend final : public gpu::SliceBackend {
 public:
  explicit HeldBackend(std::shared_ptr<Hold> hold) : hold_(std::move(hold)) {}
  std::string Name() const override { return "held cpu"; }
  Status Begin(const gpu::PreparedMesh& mesh, const Grid& grid, const gpu::PassPlan& plan) override {
    first_pass_ = true;
    return inner_.Begin(mesh, grid, plan);
  }
  Status RenderPass(int axis, uint32_t pass, const gpu::PassOutput& out, uint32_t* draws,
                    const gpu::CancelToken& cancel) override {
    if (first_pass_) {
      first_pass_ = false;
      std::unique_lock<std::mutex> lock(hold_->mutex);
      ++hold_->waiting;
      hold_->changed.notify_all();
      Status stopped;
      while (hold_->holding && stopped.ok()) {
        stopped = cancel.Check();
        hold_->changed.wait_for(lock, 2ms);
      }
      --hold_->waiting;
      if (!stopped.ok()) return stopped;
    }
    return inner_.RenderPass(axis, pass, out, draws, cancel);
  }
  Status RenderSurface(BitVolume* surface, const gpu::CancelToken& cancel) override {
    return inner_.RenderSurface(surface, cancel);
  }

 private:
  std::shared_ptr<Hold> hold_;
  gpu::CpuSliceBackend inner_{1};
  bool first_pass_ = false;
};

std::vector<std::string> Devices(const TestServer& t) {
  const v1::ServerInfo info = t.Info();
  return {info.devices().begin(), info.devices().end()};
}

bool AllDevicesAre(const TestServer& t, const std::string& name) {
  const std::vector<std::string> devices = Devices(t);
  return !devices.empty() &&
         std::all_of(devices.begin(), devices.end(), [&](const std::string& d) { return d == name; });
}

void ExpectEngineResult(const TestServer& t, const std::string& draco,
                        const v1::VoxelizeOptions& options) {
  StatusOr<client::RemoteResult> r = t.client->Voxelize(draco, options, 60s * kSlowdown);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const BitVolume expected = EngineVolume(draco, options);
  ASSERT_GT(expected.Count(), 0u);
  EXPECT_TRUE(r->volume == expected) << r->volume.Count() << " vs " << expected.Count();
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// A scratch folder, removed with everything in it.
struct ScratchDir {
  std::string path;
  ScratchDir() {
    std::string pattern = ::testing::TempDir() + "voxelizer-fault-XXXXXX";
    path = mkdtemp(pattern.data()) ? pattern : std::string();
  }
  ~ScratchDir() {
    std::error_code ignored;
    if (!path.empty()) std::filesystem::remove_all(path, ignored);
  }
};

// The real `voxelize` command, stdout and stderr to `log`. Killed and reaped on destruction
// unless the test has reaped it.
class CliProcess {
 public:
  CliProcess(std::vector<std::string> args, const std::string& log) {
    args.insert(args.begin(), VOXELIZE_CLI_BINARY);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    if (posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&actions);
  }
  ~CliProcess() {
    if (pid_ > 0 && !reaped_) (void)Kill(SIGKILL);
  }
  bool started() const { return pid_ > 0; }
  void Signal(int sig) { kill(pid_, sig); }
  // Sends `sig` and reaps the process; its wait status.
  int Kill(int sig) {
    kill(pid_, sig);
    int status = 0;
    while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    reaped_ = true;
    return status;
  }
  // Whether it is still running (not exited), without reaping it.
  bool Running() {
    siginfo_t info{};
    return waitid(P_PID, pid_, &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == 0;
  }

 private:
  pid_t pid_ = -1;
  bool reaped_ = false;
};

TEST(FaultInjectionTest, ContextCreationFailingAtStartLeavesTheOtherWorkerServing) {
  auto hold = std::make_shared<Hold>();
  auto script = std::make_shared<BuildScript>(std::set<int>{1}, [hold]() -> BackendOrError {
    return std::unique_ptr<gpu::SliceBackend>(std::make_unique<HeldBackend>(hold));
  });
  TestServer t = StartScriptedServer(2, script);
  ASSERT_TRUE(t.server) << "one worker without a context must not keep the server from starting";
  ReleaseOnExit release{script};

  std::vector<std::string> devices = Devices(t);
  ASSERT_EQ(devices.size(), 2u);
  EXPECT_EQ(std::count(devices.begin(), devices.end(), "held cpu"), 1);
  const auto failed = std::find_if(devices.begin(), devices.end(), [](const std::string& d) {
    return d.rfind("unavailable: ", 0) == 0 && d.find(kInjectedBuildError) != std::string::npos;
  });
  EXPECT_NE(failed, devices.end()) << "the failed worker should say why: " << devices[0] << "; "
                                   << devices[1];

  const std::string sphere = EncodeDraco(TestSphere());
  const std::string torus = EncodeDraco(MakeTorus({0, 0, 0}, 1.0, 0.35, 48, 16));
  ExpectEngineResult(t, sphere, Resolution(40));
  ExpectEngineResult(t, torus, Resolution(32));

  script->Release();
  ASSERT_TRUE(Eventually([&] { return AllDevicesAre(t, "held cpu"); }))
      << "the failed worker never built its context";
  EXPECT_EQ(script->builds(), 3);  // two first attempts, one retry
  EXPECT_NE(ScrapeMetrics(t.server->metrics_port()).find("voxelizer_context_restarts_total 1"),
            std::string::npos);

  // Two jobs at once, each held by a worker, shows the rebuilt worker taking jobs too.
  hold->Set(true);
  auto first = StartCall(t, sphere, Resolution(24), 30s * kSlowdown);
  auto second = StartCall(t, torus, Resolution(24), 30s * kSlowdown);
  const bool both_running = hold->WaitWaiting(2);
  hold->Set(false);
  EXPECT_TRUE(both_running) << "only one worker takes jobs after the rebuild";
  first->Join();
  second->Join();
  ASSERT_TRUE(first->result->ok()) << first->result->status().ToString();
  ASSERT_TRUE(second->result->ok()) << second->result->status().ToString();
  EXPECT_TRUE(first->result->value().volume == EngineVolume(sphere, Resolution(24)));
  EXPECT_TRUE(second->result->value().volume == EngineVolume(torus, Resolution(24)));
  EXPECT_EQ(t.Outcome("OK"), 4u);
}

TEST(FaultInjectionTest, LostContextWhoseRebuildFailsTwiceRefusesCallsUntilItIsBack) {
  auto lose = std::make_shared<std::atomic<int>>(0);
  auto begun = std::make_shared<std::atomic<int>>(0);
  // Build 1 is the first context; the loss makes the worker build 2 and 3, which fail; build 4
  // succeeds once the test releases it.
  auto script = std::make_shared<BuildScript>(std::set<int>{2, 3}, FlakyCpuBackends(lose, begun));
  TestServer t = StartScriptedServer(1, script);
  ASSERT_TRUE(t.server);
  ReleaseOnExit release{script};
  const std::string sphere = EncodeDraco(TestSphere());
  ExpectEngineResult(t, sphere, Resolution(32));

  lose->store(1);
  StatusOr<client::RemoteResult> lost = t.client->Voxelize(sphere, Resolution(32), 30s * kSlowdown);
  EXPECT_EQ(lost.status().code(), StatusCode::kUnavailable) << lost.status().ToString();
  EXPECT_NE(lost.status().message().find("injected GL_OUT_OF_MEMORY"), std::string::npos)
      << "the client should learn what failed: " << lost.status().ToString();

  // Build 4 has begun, so build 3 has failed and published that the worker has no context.
  ASSERT_TRUE(script->WaitBuilds(4));
  const std::vector<std::string> devices = Devices(t);
  ASSERT_EQ(devices.size(), 1u);
  EXPECT_EQ(devices[0].rfind("unavailable: ", 0), 0u) << devices[0];
  EXPECT_NE(devices[0].find(kInjectedBuildError), std::string::npos) << devices[0];
  constexpr int kOutageCalls = 3;
  for (int i = 0; i < kOutageCalls; ++i) {
    const auto start = std::chrono::steady_clock::now();
    StatusOr<client::RemoteResult> refused = t.client->Voxelize(sphere, Resolution(32), 20s);
    EXPECT_LT(std::chrono::steady_clock::now() - start, 10s) << "a call waited for the outage";
    EXPECT_EQ(refused.status().code(), StatusCode::kUnavailable) << refused.status().ToString();
    EXPECT_NE(refused.status().message().find("no worker has a usable GPU context"),
              std::string::npos)
        << refused.status().ToString();
  }
  EXPECT_EQ(t.Info().running(), 0u);
  EXPECT_EQ(t.Info().queue_depth(), 0u);

  script->Release();
  ASSERT_TRUE(Eventually([&] { return AllDevicesAre(t, "flaky cpu"); }))
      << "the worker never got its context back";
  ExpectEngineResult(t, sphere, Resolution(32));
  ExpectEngineResult(t, EncodeDraco(MakeTorus({0, 0, 0}, 1.0, 0.35, 48, 16)), Resolution(40));
  EXPECT_EQ(script->builds(), 4);
  // Only a build that succeeds counts as a restart.
  EXPECT_NE(ScrapeMetrics(t.server->metrics_port()).find("voxelizer_context_restarts_total 1"),
            std::string::npos);
  EXPECT_EQ(t.Outcome("UNAVAILABLE"), 1u + kOutageCalls);
  EXPECT_EQ(t.Outcome("OK"), 3u);
}

// The pool keeps a job whose context was lost until the worker's rebuild ends; the job's memory
// reservation must not wait for that: the client, told UNAVAILABLE, retries at once.
TEST(FaultInjectionTest, ALostJobsReservationIsFreeWhenItsClientHearsTheOutcome) {
  auto lose = std::make_shared<std::atomic<int>>(0);
  auto begun = std::make_shared<std::atomic<int>>(0);
  // Builds 1 and 2 are the workers' first contexts; the loss makes one worker build 3 at once,
  // with the lost job still in hand, and build 3 waits for the test's Release.
  auto script = std::make_shared<BuildScript>(std::set<int>{}, FlakyCpuBackends(lose, begun),
                                              std::set<int>{3});
  TestServer t = StartScriptedServer(2, script);
  ASSERT_TRUE(t.server);
  ReleaseOnExit release{script};
  const std::string sphere = EncodeDraco(TestSphere());

  lose->store(1);
  StatusOr<client::RemoteResult> lost = t.client->Voxelize(sphere, Resolution(48), 30s * kSlowdown);
  ASSERT_EQ(lost.status().code(), StatusCode::kUnavailable) << lost.status().ToString();
  ASSERT_TRUE(script->WaitBuilds(3)) << "the lost worker's rebuild must be under way";
  // The call's own share goes as the call finishes, which can be just after its client has the
  // status; the rebuild stays held throughout, so reaching 0 shows it is not waited for.
  EXPECT_TRUE(Eventually([&] {
    return ScrapeMetrics(t.server->metrics_port()).find("voxelizer_memory_reserved_bytes 0\n") !=
           std::string::npos;
  }, 2s * kSlowdown))
      << "the lost job still holds memory while its worker rebuilds";
  // The retry runs on the other worker meanwhile.
  ExpectEngineResult(t, sphere, Resolution(48));
}

TEST(FaultInjectionTest, LostGlContextIsRebuiltAndAgreesWithTheCpuEngine) {
  ServerConfig config = TestConfig(1);
  config.backend.kind = gpu::BackendKind::kGl;
  if (const std::string why = WhyServerCannotStart(config); !why.empty())
    GTEST_SKIP() << "no EGL device: " << why;

  auto lose = std::make_shared<std::atomic<int>>(0);
  auto begun = std::make_shared<std::atomic<int>>(0);
  auto builds = std::make_shared<std::atomic<int>>(0);
  ServerHooks hooks;
  hooks.make_backend = [=]() -> BackendOrError {
    builds->fetch_add(1);
    gpu::BackendOptions gl;
    gl.kind = gpu::BackendKind::kGl;
    BackendOrError backend = gpu::CreateBackend(gl);
    if (!backend.ok()) return backend.status();
    return std::unique_ptr<gpu::SliceBackend>(std::make_unique<gpu::testing::FlakyBackend>(
        std::move(backend).value(), lose, begun));
  };
  TestServer t = StartServer(config, hooks);
  ASSERT_TRUE(t.server);
  const std::vector<std::string> devices = Devices(t);
  ASSERT_EQ(devices.size(), 1u);
  EXPECT_EQ(devices[0].rfind("flaky gl: ", 0), 0u) << devices[0];

  const std::string torus = EncodeDraco(MakeTorus({0, 0, 0}, 1.0, 0.35, 48, 16));
  const v1::VoxelizeOptions options = Resolution(64);
  StatusOr<client::RemoteResult> before = t.client->Voxelize(torus, options, 60s * kSlowdown);
  ASSERT_TRUE(before.ok()) << before.status().ToString();
  lose->store(1);
  StatusOr<client::RemoteResult> lost = t.client->Voxelize(torus, options, 60s * kSlowdown);
  EXPECT_EQ(lost.status().code(), StatusCode::kUnavailable) << lost.status().ToString();
  EXPECT_NE(lost.status().message().find("injected GL_OUT_OF_MEMORY"), std::string::npos)
      << lost.status().ToString();

  StatusOr<client::RemoteResult> after = t.client->Voxelize(torus, options, 60s * kSlowdown);
  ASSERT_TRUE(after.ok()) << after.status().ToString();
  EXPECT_EQ(builds->load(), 2);  // the first context, and its replacement
  EXPECT_EQ(Devices(t)[0].rfind("flaky gl: ", 0), 0u) << Devices(t)[0];
  EXPECT_TRUE(after->volume == before->volume) << "the new context voxelizes differently";

  // GL agrees with the CPU engine wherever the CPU finds no near-tie (a voxel center within
  // rounding of a face), as gl_vs_cpu_gl_test.cc asserts; at ties either answer is right. Not
  // EngineVolume exactly: the CPU fallback snaps to 1/65536 voxel, GL to 1/256.
  StatusOr<Mesh> mesh = io::DecodeDracoMesh(reinterpret_cast<const uint8_t*>(torus.data()), torus.size());
  ASSERT_TRUE(mesh.ok());
  GridOptions grid_options;
  grid_options.resolution = options.resolution();
  StatusOr<Grid> grid = FitGrid(TriangleBounds(mesh.value()), grid_options);
  ASSERT_TRUE(grid.ok());
  BitVolume ties(grid->dims);
  const BitVolume cpu = gpu::testing::RunCpu(mesh.value(), grid.value(), gpu::VoxelizeOptions{},
                                             &ties, nullptr, gpu::CpuPrecision::kGlCompatible);
  ASSERT_EQ(after->volume.dims(), cpu.dims());
  ASSERT_GT(cpu.Count(), 0u);
  EXPECT_EQ(gpu::testing::Compare(cpu, after->volume, ties).outside_ties, 0u);
}

TEST(FaultInjectionTest, ClientKilledWhileItsJobRunsFreesTheWorker) {
  auto gate = std::make_shared<Gate>();
  TestServer t = StartServer(TestConfig(1, 4), GatedHooks(gate));
  ASSERT_TRUE(t.server);
  ScratchDir dir;
  ASSERT_FALSE(dir.path.empty());
  const std::string sphere = EncodeDraco(TestSphere());
  const std::string input = dir.path + "/sphere.drc", output = dir.path + "/sphere.binvox";
  const std::string log = dir.path + "/voxelize.log";
  std::ofstream(input, std::ios::binary) << sphere;

  CliProcess cli({input, "-o", output, "-r", "32", "--server", t.address(), "--retries", "0",
                  "--quiet"},
                 log);
  ASSERT_TRUE(cli.started());
  ASSERT_TRUE(gate->WaitBegun(1)) << "the job never reached the worker: " << ReadText(log);
  const int status = cli.Kill(SIGKILL);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
      << "voxelize ended before the kill: " << ReadText(log);

  EXPECT_TRUE(gate->WaitStopped(1)) << "the job did not stop through its token";
  EXPECT_TRUE(Eventually([&] {
    const v1::ServerInfo info = t.Info();
    return info.running() == 0 && info.queue_depth() == 0;
  })) << t.Info().DebugString();
  EXPECT_TRUE(Eventually([&] { return t.Outcome("CANCELLED") == 1; })) << t.Info().DebugString();
  EXPECT_FALSE(std::filesystem::exists(output));

  // The gate is still closed: the next job reaching it shows the one worker took it.
  auto next = StartCall(t, sphere, Resolution(32), 30s * kSlowdown);
  const bool taken = gate->WaitBegun(2);
  gate->Open();
  EXPECT_TRUE(taken) << "the worker is still busy with the dead client's job";
  next->Join();
  ASSERT_TRUE(next->result->ok()) << next->result->status().ToString();
  EXPECT_TRUE(next->result->value().volume == EngineVolume(sphere, Resolution(32)));
}

// Plates one voxel thick and one voxel apart along y (the wire's fastest axis), on a grid of
// about 2 * count voxels a side: a mesh of a few KiB whose reply is ~8 count^3 runs.
Mesh YPlates(int count) {
  Mesh plates;
  for (int i = 0; i < count; ++i)
    AppendMesh(plates, MakeBox({0, 2 * i + 0.3, 0}, {2.0 * count, 2 * i + 1.3, 2.0 * count}));
  return plates;
}

// Starts `voxelize` on the Draco `plates` into folder/plates.raw, waits until its job is at the
// gated worker, stops the process and opens the gate. A stopped process reads nothing: once the
// flow-control window and the socket buffers are full, the server's next write waits.
// Null (with a failure recorded) when the job never reached the worker.
std::unique_ptr<CliProcess> StartStoppedReader(const TestServer& t, Gate& gate,
                                               const std::string& plates, uint32_t resolution,
                                               const std::string& folder) {
  const std::string input = folder + "/plates.drc", log = folder + "/voxelize.log";
  std::ofstream(input, std::ios::binary) << plates;
  auto cli = std::make_unique<CliProcess>(
      std::vector<std::string>{input, "-o", folder + "/plates.raw", "-r",
                               std::to_string(resolution), "--server", t.address(), "--retries",
                               "0", "--quiet"},
      log);
  if (!cli->started() || !gate.WaitBegun(1)) {
    ADD_FAILURE() << "the job never reached the worker: " << ReadText(log);
    return nullptr;
  }
  cli->Signal(SIGSTOP);
  gate.Open();
  return cli;
}

TEST(FaultInjectionTest, ClientKilledMidStreamGivesBackItsSlotAndMemory) {
  // ~32 MiB of runs. While the client reads nothing, flow control and the socket buffers took
  // in 2 to 4 MiB here, so the reply is certain to stall mid-way.
  constexpr int kPlates = 160;
  const uint32_t resolution = 2 * kPlates;
  const std::string plates = EncodeDraco(YPlates(kPlates));
  StatusOr<Mesh> mesh = io::DecodeDracoMesh(reinterpret_cast<const uint8_t*>(plates.data()), plates.size());
  ASSERT_TRUE(mesh.ok());
  GridOptions grid_options;
  grid_options.resolution = resolution;
  StatusOr<Grid> grid = FitGrid(TriangleBounds(mesh.value()), grid_options);
  ASSERT_TRUE(grid.ok());
  // Room for one such job, not two: a second is admitted only once the first gives its
  // reservation back, which it keeps while its volume streams.
  ServerConfig config = TestConfig(1, 4);
  // Room for the whole reply: the worker finishes and the reply waits in the server's buffer.
  config.reply_buffer_bytes = uint64_t(1) << 30;
  // The gated backend is not the sweep: the volume model applies.
  const uint64_t estimate = EstimateJobBytes(mesh.value(), grid.value(), gpu::VoxelizeOptions(),
                                             gpu::EngineMemory{}, plates.size(),
                                             config.reply_buffer_bytes);
  config.memory_budget_bytes = estimate * 3 / 2;
  auto gate = std::make_shared<Gate>();
  ServerHooks hooks = GatedHooks(gate);
  hooks.chunk_bytes = 4096;
  TestServer t = StartServer(config, hooks);
  ASSERT_TRUE(t.server);

  ScratchDir dir;
  ASSERT_FALSE(dir.path.empty());
  const std::string output = dir.path + "/plates.raw";
  std::unique_ptr<CliProcess> stopped = StartStoppedReader(t, *gate, plates, resolution, dir.path);
  ASSERT_TRUE(stopped);
  CliProcess& cli = *stopped;
  ASSERT_TRUE(Eventually([&] {
    const v1::ServerInfo info = t.Info();
    return info.running() == 0 && info.queue_depth() == 0;
  }, 60s * kSlowdown)) << t.Info().DebugString();

  StatusOr<client::RemoteResult> refused = t.client->Voxelize(plates, Resolution(resolution), 30s);
  EXPECT_EQ(refused.status().code(), StatusCode::kResourceExhausted) << refused.status().ToString();
  EXPECT_NE(refused.status().message().find("memory budget"), std::string::npos)
      << refused.status().ToString();
  EXPECT_EQ(t.Outcome("OK"), 0u) << "the reply was not stuck mid-stream";
  EXPECT_TRUE(cli.Running());

  const int status = cli.Kill(SIGKILL);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << ReadText(dir.path + "/voxelize.log");
  EXPECT_TRUE(Eventually([&] { return t.Outcome("CANCELLED") == 1; })) << t.Info().DebugString();
  EXPECT_EQ(t.Outcome("OK"), 0u);
  EXPECT_FALSE(std::filesystem::exists(output));

  StatusOr<client::RemoteResult> next =
      t.client->Voxelize(plates, Resolution(resolution), 60s * kSlowdown);
  ASSERT_TRUE(next.ok()) << "the killed call kept its reservation: " << next.status().ToString();
  EXPECT_TRUE(next->volume == EngineVolume(plates, Resolution(resolution)));
  EXPECT_EQ(next->volume.Count(), uint64_t(kPlates) * resolution * resolution);
  const v1::ServerInfo info = t.Info();
  EXPECT_EQ(info.running(), 0u);
  EXPECT_EQ(info.queue_depth(), 0u);
}

}  // namespace
}  // namespace voxel::server::testing
