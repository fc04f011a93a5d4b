// Health and draining of an in-process server: SERVING, then NOT_SERVING while in-flight calls
// finish, new calls refused; and the drain timeout cancelling what is left.
#include <thread>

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
