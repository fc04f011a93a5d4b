// The real voxelizer-server binary: SIGTERM with jobs in flight drains them (or cancels them
// after --drain-timeout-ms) and exits 0.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/server/server_test_util.h"

extern char** environ;

namespace voxel::server::testing {
namespace {

class ServerProcess {
 public:
  explicit ServerProcess(std::vector<std::string> flags) {
    char dir_template[] = "/tmp/voxelizer-sigterm-XXXXXX";
    dir_ = mkdtemp(dir_template);
    port_file_ = dir_ + "/port";
    // No warm-up: the tests need their three jobs in flight at once, and a warmed worker ran
    // them too fast for that under TSan (its fresh pages are what made them slow there).
    std::vector<std::string> args = {VOXELIZER_SERVER_BINARY, "--listen=127.0.0.1:0",
                                     "--port-file=" + port_file_, "--backend=cpu",
                                     "--log-level=warn", "--warmup-resolution=0"};
    args.insert(args.end(), flags.begin(), flags.end());
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, argv[0], nullptr, nullptr, argv.data(), environ) != 0) pid_ = -1;
  }
  ~ServerProcess() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    std::remove(port_file_.c_str());
    rmdir(dir_.c_str());
  }

  // The port from --port-file, or 0 when it did not appear within `timeout`.
  int WaitForPort(std::chrono::milliseconds timeout = 20s * kSlowdown) {
    int port = 0;
    Eventually([&] {
      std::ifstream in(port_file_);
      return bool(in >> port) && port > 0;
    }, timeout);
    return port;
  }
  void Signal(int sig) { kill(pid_, sig); }
  // The exit status, or -1 when the process is still running after `timeout`.
  int WaitExit(std::chrono::milliseconds timeout = 30s * kSlowdown) {
    int status = 0;
    const bool done = Eventually([&] { return waitpid(pid_, &status, WNOHANG) == pid_; }, timeout);
    if (!done) return -1;
    exited_ = true;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  bool started() const { return pid_ > 0; }

 private:
  std::string dir_, port_file_;
  pid_t pid_ = -1;
  bool exited_ = false;
};

struct Remote {
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<client::VoxelizerClient> client;
};

// Long enough that all three are still in flight when the signal comes (~0.3 s each here; the
// CPU engine under TSan is two orders of magnitude slower, hence the smaller grid there).
constexpr uint32_t kJobResolution = kSlowdown > 1 ? 128 : 512;

// Three jobs on one worker: one running, two queued, confirmed through GetServerInfo.
std::vector<std::unique_ptr<AsyncCall>> StartThreeJobs(const client::VoxelizerClient& client,
                                                       const std::string& draco) {
  std::vector<std::unique_ptr<AsyncCall>> calls;
  for (int i = 0; i < 3; ++i) {
    auto call = std::make_unique<AsyncCall>();
    AsyncCall* raw = call.get();
    call->thread = std::thread([raw, &client, draco] {
      raw->result.emplace(client.Voxelize(draco, Resolution(kJobResolution), 60s * kSlowdown));
    });
    calls.push_back(std::move(call));
  }
  return calls;
}

bool InFlight(const client::VoxelizerClient& client, uint32_t jobs) {
  StatusOr<v1::ServerInfo> info = client.GetServerInfo(5s);
  return info.ok() && info->running() + info->queue_depth() >= jobs;
}

TEST(SigtermTest, InFlightJobsCompleteAndTheServerExitsZero) {
  ServerProcess process({"--workers=1", "--drain-timeout-ms=60000"});
  ASSERT_TRUE(process.started());
  const int port = process.WaitForPort();
  ASSERT_GT(port, 0);
  client::VoxelizerClient client(Connect(port));
  const std::string sphere = EncodeDraco(TestSphere());
  auto calls = StartThreeJobs(client, sphere);
  ASSERT_TRUE(Eventually([&] { return InFlight(client, 3); }));
  process.Signal(SIGTERM);
  for (auto& call : calls) {
    call->Join();
    EXPECT_TRUE(call->result->ok()) << call->result->status().ToString();
  }
  EXPECT_EQ(process.WaitExit(), 0);
}

TEST(SigtermTest, DrainTimeoutCancelsInFlightJobsAndTheServerExitsZero) {
  ServerProcess process({"--workers=1", "--drain-timeout-ms=0"});
  ASSERT_TRUE(process.started());
  const int port = process.WaitForPort();
  ASSERT_GT(port, 0);
  client::VoxelizerClient client(Connect(port));
  const std::string sphere = EncodeDraco(TestSphere());
  auto calls = StartThreeJobs(client, sphere);
  ASSERT_TRUE(Eventually([&] { return InFlight(client, 3); }));
  process.Signal(SIGTERM);
  int stopped = 0;
  for (auto& call : calls) {
    call->Join();
    if (call->result->ok()) continue;  // the running one may have been past its last check
    ++stopped;
    const StatusCode code = call->result->status().code();
    EXPECT_TRUE(code == StatusCode::kCancelled || code == StatusCode::kUnavailable)
        << call->result->status().ToString();
  }
  EXPECT_GE(stopped, 2);  // the queued ones at least
  EXPECT_EQ(process.WaitExit(), 0);
}

TEST(SigtermTest, SigintOnAnIdleServerExitsZero) {
  ServerProcess process({"--workers=1"});
  ASSERT_TRUE(process.started());
  ASSERT_GT(process.WaitForPort(), 0);
  process.Signal(SIGINT);
  EXPECT_EQ(process.WaitExit(), 0);
}

}  // namespace
}  // namespace voxel::server::testing
