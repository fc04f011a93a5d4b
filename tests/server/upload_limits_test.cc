// Uploads against the memory budget and the idle timeout, on the real in-process server: many
// clients that upload most of a mesh and then go quiet cannot take the budget that admission
// promises to jobs, a normal call is served beside them, and the stalled streams end once the
// idle timeout passes.
#include <fstream>
#include <latch>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "tests/server/server_test_util.h"

namespace voxel::server::testing {
namespace {

using Clock = std::chrono::steady_clock;

struct UploadOutcome {
  bool sent_all = false;  // every Write succeeded (into the transport, not necessarily read)
  Clock::time_point last_write;
  Clock::time_point ended;
  grpc::Status status;
  bool pushback = false;
};

// Sends options and then `chunks` MiB of (never decoded) mesh bytes without half-closing, so the
// server waits for more; returns once the server has ended the call.
UploadOutcome UploadAndStall(v1::Voxelizer::Stub& stub, int chunks, std::latch& written) {
  UploadOutcome outcome;
  grpc::ClientContext context;
  auto stream = stub.Voxelize(&context);
  v1::VoxelizeRequest request;
  *request.mutable_options() = Resolution(32);
  bool ok = stream->Write(request);
  request.set_mesh_chunk(std::string(size_t(1) << 20, 'x'));
  for (int i = 0; ok && i < chunks; ++i) ok = stream->Write(request);
  outcome.sent_all = ok;
  outcome.last_write = Clock::now();
  written.count_down();
  outcome.status = stream->Finish();
  outcome.ended = Clock::now();
  for (const auto& [key, value] : context.GetServerTrailingMetadata())
    outcome.pushback |= key == "grpc-retry-pushback-ms";
  return outcome;
}

// Starts the peak-RSS count again (Linux: "5" to clear_refs) at the resident memory now.
void ResetPeakRss() { std::ofstream("/proc/self/clear_refs") << "5"; }

// A line of /proc/self/status in bytes ("VmHWM:": the peak since ResetPeakRss; "VmRSS:": now)
// of this process, which holds the server and the small client side.
uint64_t StatusBytes(const std::string& key) {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind(key, 0) == 0) return std::stoull(line.substr(key.size())) * 1024;
  return 0;
}

TEST(UploadLimitsTest, StalledUploadsStayInTheBudgetAndEndAfterTheIdleTimeout) {
  // A quarter of it is set aside for what the worker keeps between jobs: 72 MiB for uploads.
  constexpr uint64_t kBudget = uint64_t(96) << 20;
  constexpr int kClients = 12;
  constexpr int kChunks = 24;  // MiB each: a 32 MiB buffer, so two fit in the budget
  constexpr auto kIdle = 3000ms;
  // Tests before this one in the same process may leave memory resident (the allocator keeps
  // what they freed), and the reset starts the peak there: it is counted from there.
  ResetPeakRss();
  const uint64_t resident_before = StatusBytes("VmRSS:");
  ServerConfig config = TestConfig(1);
  config.memory_budget_bytes = kBudget;
  config.upload_idle_timeout = kIdle;
  TestServer t = StartServer(config);
  ASSERT_TRUE(t.server);

  std::latch written(kClients);
  std::vector<UploadOutcome> outcomes(kClients);
  std::vector<std::thread> clients;
  for (int i = 0; i < kClients; ++i)
    clients.emplace_back([&, i] { outcomes[i] = UploadAndStall(*t.stub, kChunks, written); });
  written.wait();
  // The refused ones hold part of a buffer until the server has read that far: wait for them.
  EXPECT_TRUE(Eventually([&] { return t.Outcome("RESOURCE_EXHAUSTED") >= kClients - 2; }));

  // Beside the stalled uploads, a normal call finds room in the budget.
  const Clock::time_point normal_start = Clock::now();
  StatusOr<client::RemoteResult> normal = t.client->Voxelize(EncodeDraco(TestSphere()), Resolution(32), 20s);
  EXPECT_TRUE(normal.ok()) << normal.status().ToString();
  for (std::thread& c : clients) c.join();

  // By the server's answer: a client's writes can all succeed into the transport's windows
  // even when the server has already refused the upload.
  int stalled = 0, refused = 0;
  for (const UploadOutcome& o : outcomes) {
    if (o.status.error_code() == grpc::StatusCode::CANCELLED) {
      ++stalled;
      EXPECT_TRUE(o.sent_all);
      const auto idle = o.ended - o.last_write;
      EXPECT_GE(idle, kIdle - 100ms) << "ended before the idle timeout";
      // From the client's last write: the server may read the buffered rest much later (TSan).
      EXPECT_LE(idle, kIdle + 5s * kSlowdown) << "not ended by the idle timeout";
      EXPECT_GT(o.ended, normal_start) << "the normal call must meet a stalled upload";
    } else {
      ++refused;
      EXPECT_EQ(o.status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << o.status.error_message();
      EXPECT_NE(o.status.error_message().find("memory budget"), std::string::npos) << o.status.error_message();
      EXPECT_TRUE(o.pushback) << "a full budget is worth retrying: the pushback trailer says when";
    }
  }
  // 32 MiB buffers in 72 MiB: two uploads fit; the third is refused as its buffer would grow.
  EXPECT_EQ(stalled, 2);
  EXPECT_EQ(refused, kClients - 2);
  // The client sees the cancellation before the server's reaction has counted it.
  EXPECT_TRUE(Eventually([&] { return t.Outcome("CANCELLED") == uint64_t(stalled); }));
  EXPECT_EQ(t.Outcome("RESOURCE_EXHAUSTED"), uint64_t(refused));

  // Once the stalled uploads have ended, calls are served as before.
  StatusOr<client::RemoteResult> after = t.client->Voxelize(EncodeDraco(TestSphere()), Resolution(48), 20s);
  EXPECT_TRUE(after.ok()) << after.status().ToString();
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  // Sanitizers' allocators keep freed memory; elsewhere the bound is the budget plus 512 MiB.
  EXPECT_LE(StatusBytes("VmHWM:") - resident_before, kBudget + (uint64_t(512) << 20));
#endif
}

}  // namespace
}  // namespace voxel::server::testing
