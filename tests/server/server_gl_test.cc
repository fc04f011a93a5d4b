// The server on the real GL backend (llvmpipe on CI): its streamed volume equals the engine's
// on a GL context of this process. Skips when no EGL device can be had.
#include <gtest/gtest.h>

#include "common/rle.h"
#include "gpu/gl/gl_slice_backend.h"
#include "tests/server/server_test_util.h"

namespace voxel::server::testing {
namespace {

TEST(ServerGlTest, StreamedVolumeEqualsTheGlEngine) {
  ServerConfig config = TestConfig(1);
  config.backend.kind = gpu::BackendKind::kGl;
  if (const std::string why = WhyServerCannotStart(config); !why.empty())
    GTEST_SKIP() << "no EGL device: " << why;

  TestServer t = StartServer(config);
  ASSERT_TRUE(t.server);
  const v1::ServerInfo info = t.Info();
  ASSERT_EQ(info.devices_size(), 1);
  EXPECT_EQ(info.devices(0).rfind("gl: ", 0), 0u) << info.devices(0);

  const std::string draco = EncodeDraco(MakeTorus({0, 0, 0}, 1.0, 0.35, 48, 16));
  StatusOr<client::RemoteResult> r = t.client->Voxelize(draco, Resolution(64), 60s);
  ASSERT_TRUE(r.ok()) << r.status().ToString();

  StatusOr<std::unique_ptr<gpu::GlSliceBackend>> gl = gpu::GlSliceBackend::Create("auto");
  ASSERT_TRUE(gl.ok()) << gl.status().ToString();
  gpu::Voxelizer local(std::move(gl).value());
  StatusOr<Mesh> mesh = io::DecodeDracoMesh(reinterpret_cast<const uint8_t*>(draco.data()), draco.size());
  ASSERT_TRUE(mesh.ok());
  GridOptions grid_options;
  grid_options.resolution = 64;
  StatusOr<Grid> grid = FitGrid(TriangleBounds(mesh.value()), grid_options);
  ASSERT_TRUE(grid.ok());
  StatusOr<gpu::VoxelizeResult> expected =
      local.Voxelize(mesh.value(), grid.value(), gpu::VoxelizeOptions{}, gpu::CancelToken());
  ASSERT_TRUE(expected.ok()) << expected.status().ToString();
  EXPECT_TRUE(r->volume == expected->volume);
  EXPECT_EQ(r->summary.crc32(), VolumeCrc32(expected->volume));
}

}  // namespace
}  // namespace voxel::server::testing
