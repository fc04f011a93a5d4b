// A decompression bomb (tests/data/grid_bomb.drc: 156 KB that decode to a 1500 x 1500 vertex
// grid, 4,494,002 triangles) against the real in-process server:
//  - over --max-triangles it is refused from the counts its header declares, before decoding;
//  - under the limit, two decoding at once leave gRPC's threads free: health checks on fresh
//    channels keep answering.
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "client/lib/health_check.h"
#include "tests/server/server_test_util.h"

namespace voxel::server::testing {
namespace {

using Clock = std::chrono::steady_clock;

constexpr uint64_t kBombTriangles = 4'494'002;

std::string Bomb() {
  std::ifstream in(std::string(VOXEL_TEST_DATA) + "/grid_bomb.drc", std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

TEST(DecompressionBombTest, OverTheTriangleLimitItIsRefusedBeforeDecoding) {
  ServerConfig config = TestConfig(1);
  config.max_triangles = 1'000'000;
  TestServer t = StartServer(config);
  ASSERT_TRUE(t.server);
  const std::string bomb = Bomb();
  ASSERT_EQ(bomb.size(), 156'072u);
  const Clock::time_point start = Clock::now();
  StatusOr<client::RemoteResult> result = t.client->Voxelize(bomb, Resolution(32), 20s);
  const auto took = Clock::now() - start;
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(result.status().message().find(std::to_string(kBombTriangles) + " triangles exceed"),
            std::string::npos)
      << result.status().message();
  // Decoding it takes 1.4 s in Draco's own tool here; the header is read in microseconds.
  EXPECT_LT(took, 500ms);
}

// Under the triangle limit but over what the budget holds: the decode's memory (from the
// header's counts) is asked of the budget before decoding, and refused at once.
TEST(DecompressionBombTest, ADecodeOverTheMemoryBudgetIsRefusedBeforeDecoding) {
  ServerConfig config = TestConfig(1);
  config.memory_budget_bytes = uint64_t(256) << 20;
  TestServer t = StartServer(config);
  ASSERT_TRUE(t.server);
  const Clock::time_point start = Clock::now();
  StatusOr<client::RemoteResult> result = t.client->Voxelize(Bomb(), Resolution(32), 20s);
  const auto took = Clock::now() - start;
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(result.status().message().find("decoding this mesh (" + std::to_string(kBombTriangles) +
                                           " triangles)"),
            std::string::npos)
      << result.status().message();
  EXPECT_NE(result.status().message().find("send a smaller mesh"), std::string::npos)
      << "over the whole budget: not worth a retry";
  EXPECT_LT(took, 500ms * kSlowdown);
  // The hold is given back: a small mesh is served next.
  StatusOr<client::RemoteResult> next = t.client->Voxelize(EncodeDraco(TestSphere()), Resolution(16), 30s);
  ASSERT_TRUE(next.ok()) << next.status().ToString();
  EXPECT_GT(next->volume.Count(), 0u);
}

#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
TEST(DecompressionBombTest, HealthAnswersWithinASecondWhileTwoBombsDecode) {
  ServerConfig config = TestConfig(1);
  config.decode_threads = 2;
  TestServer t = StartServer(config);
  ASSERT_TRUE(t.server);
  const std::string bomb = Bomb();
  auto first = StartCall(t, bomb, Resolution(16));
  auto second = StartCall(t, bomb, Resolution(16));
  int checks = 0;
  // Until both are voxelized (their decode is the first seconds of it).
  while (!Eventually([&] { return first->result.has_value() && second->result.has_value(); }, 200ms)) {
    const Clock::time_point start = Clock::now();
    StatusOr<client::ServingStatus> health = client::CheckHealth(Connect(t.server->port()), 1000ms);
    ASSERT_TRUE(health.ok()) << "health on a fresh channel after " << checks << " checks: "
                             << health.status().ToString();
    EXPECT_EQ(*health, client::ServingStatus::kServing);
    EXPECT_LT(Clock::now() - start, 1000ms);
    ++checks;
  }
  first->Join();
  second->Join();
  ASSERT_TRUE(first->result->ok()) << first->result->status().ToString();
  ASSERT_TRUE(second->result->ok()) << second->result->status().ToString();
  EXPECT_EQ(first->result->value().header.triangles(), kBombTriangles);
  EXPECT_GE(checks, 3) << "the checks must overlap the decodes";
}
#endif

}  // namespace
}  // namespace voxel::server::testing
