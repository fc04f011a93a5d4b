// Health and draining of an in-process server: SERVING, then NOT_SERVING while in-flight calls
// finish, new calls refused; and the drain timeout cancelling what is left.
#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "tests/server/grpc_probes.h"
#include "tests/server/server_test_util.h"

namespace voxel::server::testing {
namespace {

TEST(DrainTest, HealthIsServingThenNotServingWhileInFlightCallsFinish) {
  auto gate = std::make_shared<Gate>();
  TestServer t = StartServer(TestConfig(1, 4), GatedHooks(gate));
  ASSERT_TRUE(t.server);
  EXPECT_EQ(CheckHealth(t.channel), Health::kServing);

  const std::string sphere = EncodeDraco(TestSphere());
  auto in_flight = StartCall(t, sphere, Resolution(16), 30s);
  ASSERT_TRUE(gate->WaitBegun(1));
  std::thread drain([&] { t.server->Shutdown(std::chrono::steady_clock::now() + 30s); });

  EXPECT_TRUE(Eventually([&] { return CheckHealth(t.channel) == Health::kNotServing; }));
  StatusOr<client::RemoteResult> refused = t.client->Voxelize(sphere, Resolution(16), 10s);
  EXPECT_EQ(refused.status().code(), StatusCode::kUnavailable) << refused.status().ToString();
  EXPECT_NE(refused.status().message().find("draining"), std::string::npos);

  gate->Open();
  in_flight->Join();
  EXPECT_TRUE(in_flight->result->ok()) << in_flight->result->status().ToString();
  drain.join();
  EXPECT_EQ(CheckHealth(t.channel), Health::kCallFailed);  // gone
}

TEST(DrainTest, DrainTimeoutCancelsWhatIsStillRunning) {
  auto gate = std::make_shared<Gate>();
  TestServer t = StartServer(TestConfig(1, 4), GatedHooks(gate));
  ASSERT_TRUE(t.server);
  const std::string sphere = EncodeDraco(TestSphere());
  auto running = StartCall(t, sphere, Resolution(16), 30s);
  ASSERT_TRUE(gate->WaitBegun(1));
  auto queued = StartCall(t, sphere, Resolution(16), 30s);
  ASSERT_TRUE(Eventually([&] { return t.Info().queue_depth() == 1; }));

  const auto start = std::chrono::steady_clock::now();
  t.server->Shutdown(start + 300ms);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 10s);
  EXPECT_TRUE(gate->WaitStopped(1, 1s));
  running->Join();
  queued->Join();
  for (AsyncCall* call : {running.get(), queued.get()}) {
    ASSERT_FALSE(call->result->ok());
    const StatusCode code = call->result->status().code();
    EXPECT_TRUE(code == StatusCode::kCancelled || code == StatusCode::kUnavailable)
        << call->result->status().ToString();
  }
  EXPECT_EQ(gate->Begun(), 1);  // the queued job never ran
}

// Clients that keep calling through the whole drain (before it, while in-flight calls finish,
// as the listener closes, after it) see OK or UNAVAILABLE, which they retry elsewhere; never
// CANCELLED, which a batch would take for a failure. Repeated: the window is narrow.
TEST(DrainTest, CallsAcrossTheWholeDrainNeverEndCancelled) {
  const std::string sphere = EncodeDraco(TestSphere());
  std::map<StatusCode, int> codes;
  std::string messages;  // the first few of each failing code
  for (int round = 0; round < 3; ++round) {
    TestServer t = StartServer(TestConfig(2, 8));
    ASSERT_TRUE(t.server);
    std::atomic<bool> stop{false};
    std::atomic<int> calls{0};
    std::mutex mutex;
    std::vector<std::thread> clients;
    for (int c = 0; c < 4; ++c)
      clients.emplace_back([&] {
        // Each client its own channel: some connect while draining, some after the close.
        auto channel = Connect(t.server->port());
        client::VoxelizerClient client(channel);
        while (!stop) {
          StatusOr<client::RemoteResult> r = client.Voxelize(sphere, Resolution(24), 5s * kSlowdown);
          ++calls;
          std::lock_guard<std::mutex> lock(mutex);
          if (++codes[r.status().code()] <= 3 && r.status().code() != StatusCode::kOk)
            messages += r.status().ToString() + "\n";
        }
      });
    ASSERT_TRUE(Eventually([&] { return calls >= 20; }));
    t.server->Shutdown(std::chrono::steady_clock::now() + 10s);
    std::this_thread::sleep_for(300ms);  // calls after the close: refused by the transport
    stop = true;
    for (std::thread& c : clients) c.join();
  }
  std::string seen;
  for (const auto& [code, n] : codes) seen += std::string(StatusCodeName(code)) + "=" + std::to_string(n) + " ";
  EXPECT_EQ(codes.count(StatusCode::kCancelled), 0u) << seen << messages;
  for (const auto& [code, n] : codes)
    EXPECT_TRUE(code == StatusCode::kOk || code == StatusCode::kUnavailable) << seen;
  EXPECT_GT(codes[StatusCode::kOk], 0) << seen;
  EXPECT_GT(codes[StatusCode::kUnavailable], 0) << seen;
}

TEST(DrainTest, IdleServerStopsAtOnce) {
  TestServer t = StartServer(TestConfig(2));
  ASSERT_TRUE(t.server);
  const auto start = std::chrono::steady_clock::now();
  t.server->Shutdown(start + 30s);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 5s);
  t.server->Shutdown(start + 30s);  // a second call does nothing
}

}  // namespace
}  // namespace voxel::server::testing
