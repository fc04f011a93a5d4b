#include "gpu/pass_plan.h"

#include <algorithm>
#include <chrono>
#include <random>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/shapes.h"

namespace voxel::gpu {
namespace {

Grid UnitGrid(uint32_t n) {
  Grid g;
  g.dims = glm::uvec3(n);
  g.origin = glm::dvec3(0.0);
  g.voxel_size = 1.0;
  return g;
}

Box3 MakeBounds(glm::dvec3 min, glm::dvec3 max) {
  Box3 b;
  b.Extend(min);
  b.Extend(max);
  return b;
}

// A PreparedMesh holding only what pass planning reads.
PreparedMesh Groups(const std::vector<std::pair<Box3, bool>>& boxes, uint32_t triangles = 12) {
  PreparedMesh m;
  for (const auto& [bounds, closed] : boxes) {
    Group g;
    g.first_triangle = uint32_t(m.groups.size()) * triangles;
    g.triangle_count = triangles;
    g.bounds = bounds;
    g.closed = closed;
    m.groups.push_back(g);
  }
  return m;
}

// Every group exactly once; closed passes hold closed groups only; open passes one open group.
void ExpectValidPlan(const PreparedMesh& mesh, const PassPlan& plan) {
  ASSERT_EQ(plan.boxes.size(), mesh.groups.size());
  std::vector<int> seen(mesh.groups.size(), 0);
  for (const Pass& pass : plan.passes) {
    EXPECT_FALSE(pass.groups.empty());
    if (pass.open) {
      ASSERT_EQ(pass.groups.size(), 1u);
      EXPECT_FALSE(mesh.groups[pass.groups[0]].closed);
    }
    for (uint32_t g : pass.groups) {
      ASSERT_LT(g, mesh.groups.size());
      ++seen[g];
      if (!pass.open) {
        EXPECT_TRUE(mesh.groups[g].closed);
      }
    }
  }
  for (int s : seen) EXPECT_EQ(s, 1);
}

TEST(VoxelBoxOfTest, CentersExactlyOnTheBoxFacesAreInside) {
  const Grid g = UnitGrid(10);
  VoxelBox b = VoxelBoxOf(MakeBounds({1.5, 2.5, 0.5}, {3.5, 2.5, 9.5}), g);
  EXPECT_EQ(b.lo, glm::uvec3(1, 2, 0));
  EXPECT_EQ(b.hi, glm::uvec3(4, 3, 10));
}

TEST(VoxelBoxOfTest, OnlyCentersInsideTheBoxCount) {
  const Grid g = UnitGrid(10);
  // x: centers 1.5 and 3.5 just outside; y: both just inside; z: integer bounds.
  const VoxelBox b = VoxelBoxOf(MakeBounds({1.6, 1.4, 2.0}, {3.4, 3.6, 3.0}), g);
  EXPECT_EQ(b.lo, glm::uvec3(2, 1, 2));
  EXPECT_EQ(b.hi, glm::uvec3(3, 4, 3));
}

TEST(VoxelBoxOfTest, ThinBoxBetweenCentersIsEmpty) {
  const VoxelBox b = VoxelBoxOf(MakeBounds({1.6, 0, 0}, {1.9, 5, 5}), UnitGrid(10));
  EXPECT_EQ(b.lo.x, 2u);
  EXPECT_EQ(b.hi.x, 2u);
}

TEST(VoxelBoxOfTest, ClampsToTheGrid) {
  const Grid g = UnitGrid(10);
  VoxelBox b = VoxelBoxOf(MakeBounds({-5, -5, -5}, {50, 50, 50}), g);
  EXPECT_EQ(b.lo, glm::uvec3(0));
  EXPECT_EQ(b.hi, glm::uvec3(10));
  b = VoxelBoxOf(MakeBounds({20, 20, 20}, {30, 30, 30}), g);
  EXPECT_EQ(b.lo, b.hi);
  b = VoxelBoxOf(MakeBounds({-5, -5, -5}, {-3, -3, -3}), g);
  EXPECT_EQ(b.lo, glm::uvec3(0));
  EXPECT_EQ(b.hi, glm::uvec3(0));
}

TEST(VoxelBoxOfTest, UsesOriginAndVoxelSize) {
  Grid g;
  g.dims = {8, 8, 8};
  g.origin = {-1, -1, -1};
  g.voxel_size = 0.25;
  // Centers at -1 + (k + 0.5) / 4: k = 2 -> -0.375, k = 5 -> 0.375.
  const VoxelBox b = VoxelBoxOf(MakeBounds({-0.375, -0.4, -0.3}, {0.375, 0.4, 0.3}), g);
  EXPECT_EQ(b.lo, glm::uvec3(2, 2, 3));
  EXPECT_EQ(b.hi, glm::uvec3(6, 6, 5));
}

TEST(PassPlanTest, SixtyFourDisjointSpheresBatchIntoOnePass) {
  Mesh m;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k)
        AppendMesh(m, MakeUvSphere({4.0 * i + 2, 4.0 * j + 2, 4.0 * k + 2}, 1.5, 12, 6));
  PrepOptions o;
  o.join_tolerance = 0.01;
  const PreparedMesh prepared = PrepareMesh(m, o);
  ASSERT_EQ(prepared.groups.size(), 64u);
  const Grid grid = UnitGrid(16);

  const PassPlan batched = PlanPasses(prepared, grid, true);
  ExpectValidPlan(prepared, batched);
  ASSERT_EQ(batched.passes.size(), 1u);
  EXPECT_FALSE(batched.passes[0].open);
  EXPECT_EQ(batched.passes[0].groups.size(), 64u);

  const PassPlan unbatched = PlanPasses(prepared, grid, false);
  ExpectValidPlan(prepared, unbatched);
  EXPECT_EQ(unbatched.passes.size(), 64u);
  for (uint32_t i = 0; i < unbatched.passes.size(); ++i)
    EXPECT_EQ(unbatched.passes[i].groups, std::vector<uint32_t>{i});
}

TEST(PassPlanTest, TwoOverlappingBoxesNeedTwoPasses) {
  const PreparedMesh m = Groups({{MakeBounds({1, 1, 1}, {5, 5, 5}), true},
                                 {MakeBounds({4, 4, 4}, {8, 8, 8}), true}});
  const PassPlan plan = PlanPasses(m, UnitGrid(10), true);
  ExpectValidPlan(m, plan);
  EXPECT_EQ(plan.passes.size(), 2u);
}

TEST(PassPlanTest, BoxesOverlappingOnTwoAxesOnlyShareAPass) {
  const PreparedMesh m = Groups({{MakeBounds({1, 1, 1}, {5, 5, 5}), true},
                                 {MakeBounds({2, 2, 6}, {4, 4, 8}), true}});
  EXPECT_EQ(PlanPasses(m, UnitGrid(10), true).passes.size(), 1u);
}

TEST(PassPlanTest, NearlyTouchingBoxesConflict) {
  // A ends 0.005 voxel short of center 1.5, B starts 0.005 past it: the exact voxel boxes
  // are disjoint, but both come within 0.01 voxel of voxel 1.
  const PreparedMesh near = Groups({{MakeBounds({0.2, 0.2, 0.2}, {1.495, 5, 5}), true},
                                    {MakeBounds({1.505, 0.2, 0.2}, {5, 5, 5}), true}});
  const PassPlan plan = PlanPasses(near, UnitGrid(10), true);
  EXPECT_EQ(plan.boxes[0].hi.x, 1u);
  EXPECT_EQ(plan.boxes[1].lo.x, 2u);
  EXPECT_EQ(plan.passes.size(), 2u);

  const PreparedMesh apart = Groups({{MakeBounds({0.2, 0.2, 0.2}, {1.4, 5, 5}), true},
                                     {MakeBounds({1.6, 0.2, 0.2}, {5, 5, 5}), true}});
  EXPECT_EQ(PlanPasses(apart, UnitGrid(10), true).passes.size(), 1u);
}

TEST(PassPlanTest, OpenGroupsGetTheirOwnPass) {
  const PreparedMesh m = Groups({{MakeBounds({1, 1, 1}, {2, 2, 2}), false},
                                 {MakeBounds({3, 3, 3}, {4, 4, 4}), true},
                                 {MakeBounds({5, 5, 5}, {6, 6, 6}), false},
                                 {MakeBounds({7, 7, 7}, {8, 8, 8}), true}});
  const PassPlan plan = PlanPasses(m, UnitGrid(10), true);
  ExpectValidPlan(m, plan);
  ASSERT_EQ(plan.passes.size(), 3u);
  int open = 0;
  for (const Pass& p : plan.passes) {
    if (p.open) {
      ++open;
      EXPECT_EQ(p.groups.size(), 1u);
    } else {
      EXPECT_EQ(p.groups, (std::vector<uint32_t>{1, 3}));
    }
  }
  EXPECT_EQ(open, 2);

  const PassPlan unbatched = PlanPasses(m, UnitGrid(10), false);
  ASSERT_EQ(unbatched.passes.size(), 4u);
  EXPECT_TRUE(unbatched.passes[0].open);
  EXPECT_FALSE(unbatched.passes[1].open);
}

TEST(PassPlanTest, GroupsWithEmptyVoxelBoxesAddNoPass) {
  // The thin groups fall between centers, inside the big group's box.
  const PreparedMesh m = Groups({{MakeBounds({0, 0, 0}, {10, 10, 10}), true},
                                 {MakeBounds({3.6, 3, 3}, {3.9, 6, 6}), true},
                                 {MakeBounds({4.6, 3, 3}, {4.9, 6, 6}), true}});
  const PassPlan plan = PlanPasses(m, UnitGrid(10), true);
  ExpectValidPlan(m, plan);
  EXPECT_EQ(plan.passes.size(), 1u);
}

TEST(PassPlanTest, ChainOfOverlapsNeedsOnlyTwoPasses) {
  // A-B, B-C, C-D overlap; A-C, B-D, A-D do not: a path, two colours.
  std::vector<std::pair<Box3, bool>> boxes;
  for (int i = 0; i < 4; ++i) boxes.push_back({MakeBounds({2.0 * i, 0, 0}, {2.0 * i + 3, 3, 3}), true});
  const PreparedMesh m = Groups(boxes);
  const PassPlan plan = PlanPasses(m, UnitGrid(12), true);
  ExpectValidPlan(m, plan);
  EXPECT_EQ(plan.passes.size(), 2u);
}

TEST(PassPlanTest, BiggestGroupsAreColouredFirst) {
  PreparedMesh m = Groups({{MakeBounds({0, 0, 0}, {3, 3, 3}), true},
                           {MakeBounds({2, 0, 0}, {6, 3, 3}), true}});
  m.groups[1].triangle_count = 1000;
  const PassPlan plan = PlanPasses(m, UnitGrid(10), true);
  ASSERT_EQ(plan.passes.size(), 2u);
  EXPECT_EQ(plan.passes[0].groups, std::vector<uint32_t>{1});
  EXPECT_EQ(plan.passes[1].groups, std::vector<uint32_t>{0});
}

// Random boxes: no two groups of one closed pass may have overlapping (grown) voxel boxes.
TEST(PassPlanTest, RandomBoxesNeverShareAPassWhenTheyConflict) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> pos(0, 60), size(0.1, 6);
  std::vector<std::pair<Box3, bool>> boxes;
  for (int i = 0; i < 3000; ++i) {
    const glm::dvec3 lo(pos(rng), pos(rng), pos(rng));
    boxes.push_back({MakeBounds(lo, lo + glm::dvec3(size(rng), size(rng), size(rng))), i % 10 != 0});
  }
  PreparedMesh m = Groups(boxes);
  for (uint32_t i = 0; i < m.groups.size(); ++i) m.groups[i].triangle_count = 1 + i % 17;
  const Grid grid = UnitGrid(64);
  const auto start = std::chrono::steady_clock::now();
  const PassPlan plan = PlanPasses(m, grid, true);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 2.0);
  ExpectValidPlan(m, plan);
  size_t closed_passes = 0;
  for (const Pass& pass : plan.passes) {
    if (pass.open) continue;
    ++closed_passes;
    std::vector<VoxelBox> grown;
    for (uint32_t g : pass.groups) {
      Box3 b = m.groups[g].bounds;
      b.min -= 0.01;
      b.max += 0.01;
      const VoxelBox exact = plan.boxes[g];
      if (exact.lo.x == exact.hi.x || exact.lo.y == exact.hi.y || exact.lo.z == exact.hi.z)
        continue;
      grown.push_back(VoxelBoxOf(b, grid));
    }
    for (size_t i = 0; i < grown.size(); ++i)
      for (size_t j = i + 1; j < grown.size(); ++j) {
        bool overlap = true;
        for (int a = 0; a < 3; ++a)
          overlap = overlap && grown[i].lo[a] < grown[j].hi[a] && grown[j].lo[a] < grown[i].hi[a];
        ASSERT_FALSE(overlap) << "pass shares conflicting groups";
      }
  }
  EXPECT_LT(closed_passes, 60u);  // colouring, not one pass per group
  // Same input, same plan.
  const PassPlan again = PlanPasses(m, grid, true);
  ASSERT_EQ(again.passes.size(), plan.passes.size());
  for (size_t i = 0; i < plan.passes.size(); ++i)
    EXPECT_EQ(again.passes[i].groups, plan.passes[i].groups);
}

}  // namespace
}  // namespace voxel::gpu
