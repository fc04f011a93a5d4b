// The winding vote (Vote::kWinding): on closed meshes exactly the leak-aware vote; on open ones
// the voxels of leaking columns against the exact generalized winding number at their centers
// (an independent O(triangles) sum), at least as close to it as the leak-aware vote; the same
// voxels from the sweep, from the pass-by-pass path (the GL backend's), with one or two threads
// and for any x range of the job.
#include <bit>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "gpu/cpu/cpu_slice_backend.h"
#include "gpu/voxelizer.h"
#include "gpu/winding/fast_winding_number.h"
#include "tests/gpu/engine_test_util.h"
#include "tests/support/shapes.h"

namespace voxel::gpu {
namespace {

using testing::FitOrDie;

BitVolume RunVote(const Mesh& mesh, const Grid& grid, Vote vote, VoxelizeStats* stats = nullptr,
              bool sweep = true, unsigned threads = 2, uint32_t x_begin = 0,
              uint32_t x_end = UINT32_MAX) {
  auto backend = std::make_unique<CpuSliceBackend>(threads, CpuPrecision::kExact);
  backend->set_sweep(sweep);
  Voxelizer voxelizer(std::move(backend));
  VoxelizeOptions options;
  options.vote = vote;
  options.x_begin = x_begin;
  options.x_end = x_end;
  StatusOr<VoxelizeResult> result = voxelizer.Voxelize(mesh, grid, options, CancelToken());
  EXPECT_TRUE(result.ok()) << result.status().ToString();
  if (!result.ok()) return BitVolume(grid.dims);
  if (stats != nullptr) *stats = result->stats;
  return std::move(result).value().volume;
}

// The exact inside test at every voxel center: w >= 1/2.
BitVolume ExactTruth(const Mesh& mesh, const Grid& grid) {
  std::vector<glm::dvec3> positions(mesh.positions.begin(), mesh.positions.end());
  BitVolume truth(grid.dims);
  for (uint32_t x = 0; x < grid.dims.x; ++x)
    for (uint32_t z = 0; z < grid.dims.z; ++z)
      for (uint32_t y = 0; y < grid.dims.y; ++y)
        if (ExactWindingNumber(positions, mesh.triangles, grid.Center(x, y, z)) >= 0.5)
          truth.Set(x, y, z, true);
  return truth;
}

uint64_t Differing(const BitVolume& a, const BitVolume& b) {
  uint64_t n = 0;
  for (size_t i = 0; i < a.word_count(); ++i) n += std::popcount(a.data()[i] ^ b.data()[i]);
  return n;
}

TEST(WindingVoteTest, ClosedMeshesGetTheLeakAwareVoxelsWithoutEvaluating) {
  Mesh two = MakeIcosphere(glm::dvec3(-0.4, 0, 0), 1.0, 3);
  AppendMesh(two, MakeIcosphere(glm::dvec3(0.5, 0.1, 0), 0.8, 3));
  for (const Mesh& mesh : {MakeIcosphere(glm::dvec3(0.0), 1.0, 3), MakeTorus(glm::dvec3(0.0), 1.0, 0.3, 48, 16), two}) {
    const Grid grid = FitOrDie(mesh, 40);
    VoxelizeStats stats;
    const BitVolume winding = RunVote(mesh, grid, Vote::kWinding, &stats);
    EXPECT_EQ(Differing(winding, RunVote(mesh, grid, Vote::kLeakAware)), 0u);
    EXPECT_EQ(stats.winding_evaluations, 0u);
    EXPECT_EQ(stats.winding_voxels, 0u);
  }
}

TEST(WindingVoteTest, OpenMeshesFollowTheExactWindingNumber) {
  struct Case {
    const char* name;
    Mesh mesh;
    double max_wrong_fraction;  // of the voxels the winding number decided
  };
  const Case cases[] = {
      {"box without its top", MakeBoxWithoutFace(glm::dvec3(0.0), glm::dvec3(1.0, 0.8, 0.6), BoxFace::kMaxZ), 0.01},
      {"box without a side", MakeBoxWithoutFace(glm::dvec3(0.0), glm::dvec3(1.0), BoxFace::kMinX), 0.01},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const Grid grid = FitOrDie(c.mesh, 32);
    VoxelizeStats stats;
    const BitVolume winding = RunVote(c.mesh, grid, Vote::kWinding, &stats);
    const BitVolume leak_aware = RunVote(c.mesh, grid, Vote::kLeakAware);
    const BitVolume truth = ExactTruth(c.mesh, grid);
    ASSERT_GT(stats.winding_voxels, 0u) << "the open mesh leaks somewhere";
    EXPECT_GT(stats.winding_evaluations, 0u);
    const uint64_t wrong = Differing(winding, truth);
    EXPECT_LE(wrong, Differing(leak_aware, truth));
    EXPECT_LE(double(wrong), c.max_wrong_fraction * double(stats.winding_voxels))
        << wrong << " of " << stats.winding_voxels << " decided voxels differ from the exact truth";
  }
}

TEST(WindingVoteTest, SweepPassesThreadsAndRangesGiveTheSameVoxels) {
  Mesh mesh = MakeBoxWithoutFace(glm::dvec3(0.0), glm::dvec3(1.0, 0.7, 0.9), BoxFace::kMaxY);
  AppendMesh(mesh, MakeIcosphere(glm::dvec3(0.5, 0.4, 0.45), 0.3, 2));  // a closed part inside
  const Grid grid = FitOrDie(mesh, 45);  // cells of 2 voxels; odd dims end in a short cell
  VoxelizeStats stats;
  const BitVolume whole = RunVote(mesh, grid, Vote::kWinding, &stats);
  ASSERT_GT(stats.winding_voxels, 0u);
  EXPECT_EQ(Differing(whole, RunVote(mesh, grid, Vote::kWinding, nullptr, /*sweep=*/false)), 0u)
      << "pass by pass (the GL backend's path) differs from the sweep";
  EXPECT_EQ(Differing(whole, RunVote(mesh, grid, Vote::kWinding, nullptr, true, /*threads=*/1)), 0u);
  for (const auto& [b, e] : {std::pair<uint32_t, uint32_t>{0, 7}, {7, 30}, {30, UINT32_MAX}}) {
    const BitVolume part = RunVote(mesh, grid, Vote::kWinding, nullptr, true, 2, b, e);
    for (uint32_t x = 0; x < grid.dims.x; ++x)
      for (uint32_t z = 0; z < grid.dims.z; ++z)
        for (uint32_t y = 0; y < grid.dims.y; ++y) {
          const bool in_range = x >= b && x < e;
          ASSERT_EQ(part.Get(x, y, z), in_range && whole.Get(x, y, z))
              << "range [" << b << ", " << e << ") at " << x << " " << y << " " << z;
        }
  }
}

}  // namespace
}  // namespace voxel::gpu
