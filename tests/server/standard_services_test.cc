// The standard services beside ours: grpc.health.v1 and server reflection.
#include <gtest/gtest.h>

#include "tests/server/grpc_probes.h"
#include "tests/server/server_test_util.h"

namespace voxel::server::testing {
namespace {

TEST(StandardServicesTest, HealthSaysServingOnceStarted) {
  TestServer t = StartServer(TestConfig(1));
  ASSERT_TRUE(t.server);
  EXPECT_EQ(CheckHealth(t.channel), Health::kServing);
}

TEST(StandardServicesTest, ReflectionListsTheVoxelizerService) {
  TestServer t = StartServer(TestConfig(1));
  ASSERT_TRUE(t.server);
  const std::string reply = ListServicesReply(t.channel);
  EXPECT_NE(reply.find("voxelizer.v1.Voxelizer"), std::string::npos) << reply.size() << " bytes";
  EXPECT_NE(reply.find("grpc.health.v1.Health"), std::string::npos);
}

}  // namespace
}  // namespace voxel::server::testing
