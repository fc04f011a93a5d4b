// The workers' warm-up: its grid fitted to what a worker keeps, what it leaves kept, and a
// warmed server's answers equal to the engine's.
#include "server/worker_warmup.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "gpu/cpu/cpu_slice_backend.h"
#include "gpu/job_memory.h"
#include "tests/server/server_test_util.h"

namespace voxel::server::testing {
namespace {

gpu::Voxelizer CpuVoxelizer() { return gpu::Voxelizer(std::make_unique<gpu::CpuSliceBackend>(1)); }

uint64_t SweepEstimateAt(const Mesh& sphere, uint32_t resolution) {
  GridOptions options;
  options.resolution = resolution;
  options.max_voxels = UINT64_MAX;
  StatusOr<Grid> grid = FitGrid(TriangleBounds(sphere), options);
  EXPECT_TRUE(grid.ok()) << grid.status().ToString();
  gpu::EngineMemory engine;
  engine.sweep = true;
  engine.threads = 1;
  return gpu::EstimateEngineBytes(sphere, grid.value(), gpu::VoxelizeOptions(), engine);
}

TEST(WorkerWarmupTest, TheSphereIsClosedAndItsVolumeIsTheBall) {
  const Mesh sphere = WarmupSphere();
  EXPECT_EQ(sphere.triangles.size(), 65024u);
  // Closed: every edge is used once in each direction.
  std::map<std::pair<uint32_t, uint32_t>, int> directed;
  for (const glm::uvec3& t : sphere.triangles)
    for (int i = 0; i < 3; ++i) ++directed[{t[i], t[(i + 1) % 3]}];
  for (const auto& [edge, count] : directed) {
    ASSERT_EQ(count, 1) << edge.first << "-" << edge.second;
    ASSERT_EQ(directed.count({edge.second, edge.first}), 1u) << edge.first << "-" << edge.second;
  }
  gpu::Voxelizer voxelizer = CpuVoxelizer();
  StatusOr<Grid> grid = FitGrid(TriangleBounds(sphere), GridOptions{64});
  ASSERT_TRUE(grid.ok());
  StatusOr<gpu::VoxelizeResult> result =
      voxelizer.Voxelize(sphere, grid.value(), gpu::VoxelizeOptions(), gpu::CancelToken());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const double ball = 4.0 / 3.0 * 3.14159265358979 * std::pow(32.0, 3);
  EXPECT_NEAR(double(result->volume.Count()), ball, 0.02 * ball);
}

TEST(WorkerWarmupTest, TheGridIsHalvedUntilItsEstimateFitsWhatAWorkerKeeps) {
  const Mesh sphere = WarmupSphere();
  gpu::Voxelizer voxelizer = CpuVoxelizer();
  WarmupOptions options;
  options.resolution = 512;
  options.cpu_threads = 1;

  options.keep_bytes = UINT64_MAX;
  std::optional<Grid> grid = WarmupGrid(sphere, options, voxelizer);
  ASSERT_TRUE(grid);
  EXPECT_EQ(std::max({grid->dims.x, grid->dims.y, grid->dims.z}), 512u);

  const uint64_t at_128 = SweepEstimateAt(sphere, 128);
  ASSERT_LT(at_128, SweepEstimateAt(sphere, 256));
  options.keep_bytes = at_128;
  grid = WarmupGrid(sphere, options, voxelizer);
  ASSERT_TRUE(grid);
  EXPECT_EQ(std::max({grid->dims.x, grid->dims.y, grid->dims.z}), 128u)
      << "the largest of 512, 256, 128 that fits";

  options.keep_bytes = SweepEstimateAt(sphere, 16) - 1;
  EXPECT_FALSE(WarmupGrid(sphere, options, voxelizer)) << "not even 16^3 fits";
  options.resolution = 0;
  options.keep_bytes = UINT64_MAX;
  EXPECT_FALSE(WarmupGrid(sphere, options, voxelizer));
  EXPECT_FALSE(MakeWorkerWarmup(options)) << "resolution 0: no warm-up";
}

TEST(WorkerWarmupTest, TheWorkerKeepsWarmBuffersWithinItsBound) {
  gpu::Voxelizer voxelizer = CpuVoxelizer();
  ASSERT_EQ(voxelizer.KeptBytes(), 0u) << "a fresh engine keeps nothing";
  WarmupOptions options;
  options.resolution = 128;
  options.cpu_threads = 1;
  options.keep_bytes = uint64_t(64) << 20;
  const std::function<Status(gpu::Voxelizer&)> warm_up = MakeWorkerWarmup(options);
  ASSERT_TRUE(warm_up);
  ASSERT_TRUE(warm_up(voxelizer).ok());
  const uint64_t kept = voxelizer.KeptBytes();
  EXPECT_GT(kept, 0u) << "the warm-up's buffers stay for the first job";
  EXPECT_LE(kept, options.keep_bytes);

  // A bound below what the 128^3 job's buffers take: the grid shrinks, and what stays fits.
  gpu::Voxelizer second = CpuVoxelizer();
  options.keep_bytes = kept / 2;
  ASSERT_TRUE(MakeWorkerWarmup(options)(second).ok());
  EXPECT_LE(second.KeptBytes(), options.keep_bytes);
}

TEST(WorkerWarmupTest, AWarmedServerAnswersAsTheEngineDoes) {
  ServerConfig config = TestConfig(2);
  config.warmup_resolution = 96;
  TestServer t = StartServer(config);
  ASSERT_TRUE(t.server);
  for (const Mesh& mesh : {TestSphere(), MakeTorus({0.3, 0.1, -0.2}, 1.0, 0.35, 48, 24)}) {
    const std::string draco = EncodeDraco(mesh);
    for (uint32_t resolution : {24u, 80u}) {
      StatusOr<client::RemoteResult> r = t.client->Voxelize(draco, Resolution(resolution), 60s);
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      EXPECT_TRUE(r->volume == EngineVolume(draco, Resolution(resolution))) << resolution;
    }
  }
}

}  // namespace
}  // namespace voxel::server::testing
