// Engine behaviour on analytic shapes, on the CPU reference backend (GL equality is checked
// separately in gl_vs_cpu_gl_test).
#include <bit>
#include <cmath>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "tests/support/shapes.h"
#include "tests/gpu/engine_test_util.h"

namespace voxel::gpu {
namespace {

using testing::FitOrDie;
using testing::RunCpu;

Grid UnitGrid(glm::uvec3 dims) {
  Grid grid;
  grid.dims = dims;
  grid.voxel_size = 1.0;
  return grid;
}

VoxelizeOptions WithMethod(Method method) {
  VoxelizeOptions options;
  options.method = method;
  return options;
}

TEST(VoxelizerTest, CubeCountIsExact) {
  // Faces strictly between centers: voxels 2..10 on x, 3..8 on y, 1..13 on z.
  const Mesh cube = MakeBox({2.3, 2.7, 0.6}, {10.9, 8.6, 13.8});
  for (Method m : {Method::kGrouped, Method::kTraditional, Method::kAxisX, Method::kAxisY, Method::kAxisZ}) {
    const BitVolume v = RunCpu(cube, UnitGrid({16, 16, 16}), WithMethod(m));
    EXPECT_EQ(v.Count(), 9u * 6u * 13u) << int(m);
    EXPECT_TRUE(v.Get(2, 3, 1));
    EXPECT_FALSE(v.Get(1, 3, 1));
    EXPECT_FALSE(v.Get(10, 9, 13));
  }
}

TEST(VoxelizerTest, CenterOnAFaceIsInsideAtMinAndOutsideAtMax) {
  const Mesh cube = MakeBox({2.5, 2.5, 2.5}, {10.5, 10.5, 10.5});
  const BitVolume v = RunCpu(cube, UnitGrid({16, 16, 16}), WithMethod(Method::kGrouped));
  EXPECT_EQ(v.Count(), 8u * 8u * 8u);
  EXPECT_TRUE(v.Get(2, 2, 2));
  EXPECT_TRUE(v.Get(9, 9, 9));
  EXPECT_FALSE(v.Get(10, 9, 9));
}

TEST(VoxelizerTest, SphereVolumeWithinOnePercentAt128) {
  const double r = 1.0;
  const Mesh sphere = MakeIcosphere({0, 0, 0}, r, 6);
  const Grid grid = FitOrDie(sphere, 128);
  const BitVolume v = RunCpu(sphere, grid, WithMethod(Method::kGrouped));
  const double volume = double(v.Count()) * std::pow(grid.voxel_size, 3);
  EXPECT_NEAR(volume / (4.0 / 3.0 * M_PI * r * r * r), 1.0, 0.01);
}

TEST(VoxelizerTest, GroupedGivesUnionOfInterpenetratingCubesTraditionalLeavesXorHole) {
  Mesh mesh = MakeBox({1.2, 1.2, 1.2}, {9.7, 9.7, 9.7});
  AppendMesh(mesh, MakeBox({5.2, 5.2, 5.2}, {13.7, 13.7, 13.7}));
  const Grid grid = UnitGrid({16, 16, 16});
  const BitVolume grouped = RunCpu(mesh, grid, WithMethod(Method::kGrouped));
  const BitVolume traditional = RunCpu(mesh, grid, WithMethod(Method::kTraditional));
  // Union: two 9^3 cubes (voxels 1..9 and 5..13) overlapping in 5^3.
  EXPECT_EQ(grouped.Count(), 2u * 729u - 125u);
  EXPECT_TRUE(grouped.Get(7, 7, 7));
  // Whole-mesh parity XORs the overlap away.
  EXPECT_EQ(traditional.Count(), 2u * 729u - 2u * 125u);
  EXPECT_FALSE(traditional.Get(7, 7, 7));
}

TEST(VoxelizerTest, CubeWithOneFaceMissingIsFilledByTheVote) {
  const Mesh open = MakeBoxWithoutFace({2.3, 2.3, 2.3}, {10.7, 10.7, 10.7}, BoxFace::kMaxZ);
  const Grid grid = UnitGrid({16, 16, 16});
  for (Vote vote : {Vote::kLeakAware, Vote::kPlain}) {
    VoxelizeOptions options;
    options.vote = vote;
    const BitVolume v = RunCpu(open, grid, options);
    EXPECT_EQ(v.Count(), 729u) << int(vote);
  }
  // Along z the missing face leaks: the single-axis result is wrong, which the vote repairs.
  const BitVolume z_only = RunCpu(open, grid, WithMethod(Method::kAxisZ));
  EXPECT_NE(z_only.Count(), 729u);
}

TEST(VoxelizerTest, NestedClosedShellsAreFilledByTheirUnion) {
  // A small closed ball inside a bigger one is its own group: OR per axis gives the outer ball,
  // the documented behaviour (nested shells are not treated as cavities).
  Mesh mesh = MakeIcosphere({0, 0, 0}, 1.0, 4);
  const Mesh inner = MakeIcosphere({0, 0, 0}, 0.5, 3);
  AppendMesh(mesh, inner);
  const Grid grid = FitOrDie(mesh, 48);
  const BitVolume nested = RunCpu(mesh, grid, WithMethod(Method::kGrouped));
  const BitVolume outer = RunCpu(MakeIcosphere({0, 0, 0}, 1.0, 4), grid, WithMethod(Method::kGrouped));
  EXPECT_EQ(nested, outer);
  // Whole-mesh parity instead carves the inner ball out (a hollow shell).
  const BitVolume traditional = RunCpu(mesh, grid, WithMethod(Method::kTraditional));
  EXPECT_LT(traditional.Count(), outer.Count());
}

TEST(VoxelizerTest, SixtyFourDisjointSpheresTakeOnePassBatchedAndSixtyFourUnbatched) {
  Mesh mesh;
  for (int i = 0; i < 64; ++i)
    AppendMesh(mesh, MakeUvSphere({(i % 4) * 3.0, (i / 4 % 4) * 3.0, (i / 16) * 3.0}, 1.2, 16, 8));
  const Grid grid = FitOrDie(mesh, 64);
  VoxelizeOptions batched;
  VoxelizeOptions unbatched;
  unbatched.batching = false;
  VoxelizeStats batched_stats, unbatched_stats;
  const BitVolume a = RunCpu(mesh, grid, batched, nullptr, &batched_stats);
  const BitVolume b = RunCpu(mesh, grid, unbatched, nullptr, &unbatched_stats);
  EXPECT_EQ(a, b);
  EXPECT_EQ(batched_stats.groups, 64u);
  for (int axis = 0; axis < 3; ++axis) {
    EXPECT_EQ(batched_stats.passes[axis], 1u);
    EXPECT_EQ(unbatched_stats.passes[axis], 64u);
  }
}

TEST(VoxelizerTest, SurfaceModeCoversEveryTouchedVoxelAndSolidPlusSurfaceContainsBoth) {
  const Mesh sphere = MakeIcosphere({0, 0, 0}, 1.0, 3);
  const Grid grid = FitOrDie(sphere, 32, 2);
  VoxelizeOptions solid_options, surface_options, both_options;
  surface_options.mode = Mode::kSurface;
  both_options.mode = Mode::kSolidAndSurface;
  const BitVolume solid = RunCpu(sphere, grid, solid_options);
  const BitVolume surface = RunCpu(sphere, grid, surface_options);
  const BitVolume both = RunCpu(sphere, grid, both_options);
  BitVolume expected = solid;
  expected.OrWith(surface);
  EXPECT_EQ(both, expected);
  EXPECT_GT(surface.Count(), 0u);
  // Every vertex lies in a surface voxel.
  for (const glm::vec3& p : sphere.positions) {
    const glm::dvec3 g = grid.ToGrid(glm::dvec3(p));
    EXPECT_TRUE(surface.Get(uint32_t(g.x), uint32_t(g.y), uint32_t(g.z)));
  }
  // A shell is thin: surface voxels far fewer than solid ones.
  EXPECT_LT(surface.Count(), solid.Count());
}

TEST(VoxelizerTest, CancelledTokenStopsTheJob) {
  const Mesh sphere = MakeIcosphere({0, 0, 0}, 1.0, 2);
  Voxelizer voxelizer(std::make_unique<CpuSliceBackend>(1));
  CancelToken token;
  token.Cancel();
  const StatusOr<VoxelizeResult> r =
      voxelizer.Voxelize(sphere, FitOrDie(sphere, 16), VoxelizeOptions(), token);
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
}

TEST(VoxelizerTest, PassedDeadlineEndsTheJob) {
  const Mesh sphere = MakeIcosphere({0, 0, 0}, 1.0, 2);
  Voxelizer voxelizer(std::make_unique<CpuSliceBackend>(1));
  const CancelToken token(std::chrono::steady_clock::now() - std::chrono::seconds(1));
  const StatusOr<VoxelizeResult> r =
      voxelizer.Voxelize(sphere, FitOrDie(sphere, 16), VoxelizeOptions(), token);
  EXPECT_EQ(r.status().code(), StatusCode::kDeadlineExceeded);
}

// An open bowl (lower half of a sphere, no lid): every vertical column crosses it once and
// leaks. The winding-number answer is the half ball, which the vote must still find.
TEST(VoxelizerTest, OpenBowlIsFilledAsItsHalfBall) {
  const Mesh sphere = MakeUvSphere({0, 0, 0}, 1.0, 64, 32);
  Mesh bowl;
  bowl.positions = sphere.positions;
  for (const glm::uvec3& t : sphere.triangles) {
    const float cz = (sphere.positions[t.x].z + sphere.positions[t.y].z + sphere.positions[t.z].z) / 3;
    if (cz < 0) bowl.triangles.push_back(t);
  }
  const Grid grid = FitOrDie(sphere, 48);
  BitVolume half_ball(grid.dims);
  for (uint32_t x = 0; x < grid.dims.x; ++x)
    for (uint32_t y = 0; y < grid.dims.y; ++y)
      for (uint32_t z = 0; z < grid.dims.z; ++z) {
        const glm::dvec3 c = grid.Center(x, y, z);
        if (c.z < 0 && glm::dot(c, c) < 1.0) half_ball.Set(x, y, z);
      }
  auto iou = [&](const BitVolume& v) {
    uint64_t both = 0, either = 0;
    for (size_t i = 0; i < v.word_count(); ++i) {
      both += std::popcount(v.data()[i] & half_ball.data()[i]);
      either += std::popcount(v.data()[i] | half_ball.data()[i]);
    }
    return double(both) / double(either);
  };
  VoxelizeOptions plain;
  plain.vote = Vote::kPlain;
  const double leak_aware_iou = iou(RunCpu(bowl, grid, VoxelizeOptions()));
  const double plain_iou = iou(RunCpu(bowl, grid, plain));
  EXPECT_GT(leak_aware_iou, 0.98);
  EXPECT_GE(leak_aware_iou, plain_iou - 1e-3);
}

}  // namespace
}  // namespace voxel::gpu
