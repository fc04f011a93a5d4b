#include "gpu/mesh_prep.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "common/shapes.h"

namespace voxel::gpu {
namespace {

PreparedMesh Prep(const Mesh& m, Grouping grouping, double tolerance = 0.0) {
  PrepOptions o;
  o.grouping = grouping;
  o.join_tolerance = tolerance;
  return PrepareMesh(m, o);
}

Mesh Concat(std::initializer_list<Mesh> parts) {
  Mesh m;
  for (const Mesh& p : parts) AppendMesh(m, p);
  return m;
}

// Output invariants every call must meet.
void ExpectWellFormed(const PreparedMesh& p) {
  uint32_t next = 0;
  for (const Group& g : p.groups) {
    EXPECT_EQ(g.first_triangle, next);
    EXPECT_GT(g.triangle_count, 0u);
    next += g.triangle_count;
    for (uint32_t i = g.first_triangle; i < g.first_triangle + g.triangle_count; ++i)
      for (int c = 0; c < 3; ++c) {
        ASSERT_LT(p.triangles[i][c], p.positions.size());
        const glm::dvec3 v(p.positions[p.triangles[i][c]]);
        EXPECT_TRUE(glm::all(glm::greaterThanEqual(v, g.bounds.min)));
        EXPECT_TRUE(glm::all(glm::lessThanEqual(v, g.bounds.max)));
      }
  }
  EXPECT_EQ(next, p.triangles.size());
  EXPECT_EQ(p.triangles.size() + p.dropped_degenerate + p.dropped_invalid, p.triangles_in);
}

double SignedVolume(const PreparedMesh& p, const Group& g) {
  double v = 0.0;
  for (uint32_t i = g.first_triangle; i < g.first_triangle + g.triangle_count; ++i) {
    const glm::uvec3 t = p.triangles[i];
    v += glm::dot(glm::dvec3(p.positions[t.x]),
                  glm::cross(glm::dvec3(p.positions[t.y]), glm::dvec3(p.positions[t.z])));
  }
  return v / 6.0;
}

TEST(MeshPrepTest, WeldingMergesSplitSeamsIntoOneClosedGroup) {
  const Mesh soup = Unweld(MakeBox({0, 0, 0}, {1, 2, 3}));
  ASSERT_EQ(soup.positions.size(), 36u);
  for (Grouping grouping : {Grouping::kComponents, Grouping::kAdaptive, Grouping::kSingle}) {
    const PreparedMesh p = Prep(soup, grouping, 0.01);
    ExpectWellFormed(p);
    EXPECT_EQ(p.positions.size(), 8u);
    EXPECT_EQ(p.triangles.size(), 12u);
    EXPECT_EQ(p.components, 1u);
    ASSERT_EQ(p.groups.size(), 1u);
    EXPECT_TRUE(p.groups[0].closed);
    EXPECT_EQ(p.groups[0].bounds.min, glm::dvec3(0, 0, 0));
    EXPECT_EQ(p.groups[0].bounds.max, glm::dvec3(1, 2, 3));
  }
}

TEST(MeshPrepTest, NegativeZeroWeldsWithPositiveZero) {
  Mesh m = Unweld(MakeBox({-1, -1, -1}, {0, 0, 0}));
  // Flip the sign of every zero on half of the triangles: still the same points.
  for (size_t i = 0; i < m.positions.size() / 2; ++i)
    for (int c = 0; c < 3; ++c)
      if (m.positions[i][c] == 0.0f) m.positions[i][c] = -0.0f;
  const PreparedMesh p = Prep(m, Grouping::kComponents);
  EXPECT_EQ(p.positions.size(), 8u);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_TRUE(p.groups[0].closed);
}

TEST(MeshPrepTest, DegenerateTrianglesAreDroppedAndCounted) {
  Mesh m = MakeBox({0, 0, 0}, {1, 1, 1});
  const uint32_t n = uint32_t(m.positions.size());
  m.positions.push_back(m.positions[0]);          // n: same position as vertex 0
  m.positions.push_back({0.5f, 0.5f, 0.5f});      // n + 1
  m.positions.push_back({1.0f, 1.0f, 1.0f});      // n + 2: collinear with 0 and n + 1
  m.triangles.push_back({0, 0, 1});               // repeated index
  m.triangles.push_back({0, n, 1});               // repeated once welded
  m.triangles.push_back({0, n + 1, n + 2});       // zero area
  const PreparedMesh p = Prep(m, Grouping::kComponents);
  ExpectWellFormed(p);
  EXPECT_EQ(p.triangles_in, 15u);
  EXPECT_EQ(p.dropped_degenerate, 3u);
  EXPECT_EQ(p.dropped_invalid, 0u);
  EXPECT_EQ(p.triangles.size(), 12u);
  EXPECT_EQ(p.positions.size(), 8u);  // vertices only degenerate triangles used are gone
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_TRUE(p.groups[0].closed);
}

TEST(MeshPrepTest, TinyButNonZeroAreaTriangleIsKept) {
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0.5f, 1e-30f, 0}};
  m.triangles = {{0, 1, 2}};
  const PreparedMesh p = Prep(m, Grouping::kComponents);
  EXPECT_EQ(p.dropped_degenerate, 0u);
  EXPECT_EQ(p.triangles.size(), 1u);
}

TEST(MeshPrepTest, OutOfRangeIndicesAndNonFinitePositionsAreDropped) {
  Mesh m = MakeBox({0, 0, 0}, {1, 1, 1});
  const uint32_t n = uint32_t(m.positions.size());
  m.positions.push_back({std::numeric_limits<float>::quiet_NaN(), 0, 0});
  m.positions.push_back({0, std::numeric_limits<float>::infinity(), 0});
  m.triangles.push_back({0, 1, n + 2});     // out of range
  m.triangles.push_back({0, 1, 0xFFFFFFFFu});
  m.triangles.push_back({0, n, 1});         // NaN
  m.triangles.push_back({n + 1, 0, 1});     // infinity
  const PreparedMesh p = Prep(m, Grouping::kAdaptive, 0.1);
  ExpectWellFormed(p);
  EXPECT_EQ(p.triangles_in, 16u);
  EXPECT_EQ(p.dropped_invalid, 4u);
  EXPECT_EQ(p.dropped_degenerate, 0u);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_TRUE(p.groups[0].closed);
  for (const glm::vec3& v : p.positions) EXPECT_TRUE(std::isfinite(v.x + v.y + v.z));
}

TEST(MeshPrepTest, EmptyMeshGivesNoGroups) {
  const PreparedMesh p = Prep(Mesh{}, Grouping::kAdaptive, 1.0);
  EXPECT_EQ(p.triangles_in, 0u);
  EXPECT_EQ(p.components, 0u);
  EXPECT_TRUE(p.groups.empty());
  EXPECT_TRUE(p.positions.empty());
}

TEST(MeshPrepTest, TwoDisjointSpheresGiveTwoClosedGroups) {
  const Mesh m = Concat({MakeUvSphere({0, 0, 0}, 1, 16, 8), MakeUvSphere({3, 0, 0}, 1, 16, 8)});
  const PreparedMesh p = Prep(m, Grouping::kAdaptive, 0.05);
  ExpectWellFormed(p);
  EXPECT_EQ(p.components, 2u);
  ASSERT_EQ(p.groups.size(), 2u);
  EXPECT_TRUE(p.groups[0].closed);
  EXPECT_TRUE(p.groups[1].closed);
  EXPECT_NEAR(p.groups[0].bounds.max.x, 1.0, 1e-6);
  EXPECT_NEAR(p.groups[1].bounds.min.x, 2.0, 1e-6);
}

TEST(MeshPrepTest, InterpenetratingClosedBoxesAreNeverJoined) {
  const Mesh m = Concat({MakeBox({0, 0, 0}, {2, 2, 2}), MakeBox({1, 1, 1}, {3, 3, 3})});
  const PreparedMesh p = Prep(m, Grouping::kAdaptive, 0.5);
  ExpectWellFormed(p);
  EXPECT_EQ(p.components, 2u);
  ASSERT_EQ(p.groups.size(), 2u);
  EXPECT_TRUE(p.groups[0].closed && p.groups[1].closed);
}

TEST(MeshPrepTest, BoxWithMissingFaceIsOpen) {
  const PreparedMesh p =
      Prep(MakeBoxWithoutFace({0, 0, 0}, {1, 1, 1}, BoxFace::kMinY), Grouping::kComponents);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_FALSE(p.groups[0].closed);
}

TEST(MeshPrepTest, ClosednessIsEdgeParityNotManifoldness) {
  // A triangle and its mirror image: every edge used twice, so parity cancels everywhere.
  Mesh two_sided;
  two_sided.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  two_sided.triangles = {{0, 1, 2}, {0, 2, 1}};
  PreparedMesh p = Prep(two_sided, Grouping::kComponents);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_TRUE(p.groups[0].closed);

  // A box with an extra fin on one edge: that edge is used three times.
  Mesh fin = MakeBox({0, 0, 0}, {1, 1, 1});
  fin.positions.push_back({0.5f, -1.0f, -1.0f});
  fin.triangles.push_back({0, 1, uint32_t(fin.positions.size() - 1)});
  p = Prep(fin, Grouping::kComponents);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_FALSE(p.groups[0].closed);
}

// A closed box cut at z = 0.5 into two trays; the upper one lifted by `gap`. Each tray is open,
// their rims run along each other.
Mesh SplitBox(double gap) {
  return Concat({MakeBoxWithoutFace({0, 0, 0}, {1, 1, 0.5}, BoxFace::kMaxZ),
                 MakeBoxWithoutFace({0, 0, 0.5 + gap}, {1, 1, 1}, BoxFace::kMinZ)});
}

TEST(MeshPrepTest, AdaptiveJoinsOpenHalvesWhoseSeamIsWithinTolerance) {
  const PreparedMesh p = Prep(SplitBox(1e-4), Grouping::kAdaptive, 1e-3);
  ExpectWellFormed(p);
  EXPECT_EQ(p.components, 2u);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_EQ(p.groups[0].triangle_count, 20u);
  // The seam's edges are not shared, so by edge parity the joined group is still open.
  EXPECT_FALSE(p.groups[0].closed);
  EXPECT_EQ(p.groups[0].bounds.min, glm::dvec3(0, 0, 0));
  EXPECT_EQ(p.groups[0].bounds.max, glm::dvec3(1, 1, 1));
}

TEST(MeshPrepTest, ComponentsGroupingKeepsOpenHalvesApart) {
  const PreparedMesh p = Prep(SplitBox(1e-4), Grouping::kComponents, 1e-3);
  EXPECT_EQ(p.components, 2u);
  ASSERT_EQ(p.groups.size(), 2u);
  EXPECT_FALSE(p.groups[0].closed);
  EXPECT_FALSE(p.groups[1].closed);
}

TEST(MeshPrepTest, AdaptiveDoesNotJoinSeamsFartherThanTolerance) {
  EXPECT_EQ(Prep(SplitBox(1e-2), Grouping::kAdaptive, 1e-3).groups.size(), 2u);
}

TEST(MeshPrepTest, ZeroToleranceMeansNoJoining) {
  EXPECT_EQ(Prep(SplitBox(1e-4), Grouping::kAdaptive, 0.0).groups.size(), 2u);
  EXPECT_EQ(Prep(SplitBox(1e-4), Grouping::kAdaptive, -1.0).groups.size(), 2u);
}

TEST(MeshPrepTest, AdaptiveJoinsSeamOffsetSideways) {
  // Upper tray shifted in x and y by 1e-4: its rim vertices lie beside the lower rim's edges.
  const Mesh m = Concat({MakeBoxWithoutFace({0, 0, 0}, {1, 1, 0.5}, BoxFace::kMaxZ),
                         MakeBoxWithoutFace({1e-4, 1e-4, 0.5}, {1 + 1e-4, 1 + 1e-4, 1},
                                            BoxFace::kMinZ)});
  EXPECT_EQ(Prep(m, Grouping::kAdaptive, 1e-3).groups.size(), 1u);
}

TEST(MeshPrepTest, OpenPiecesTouchingAtOneVertexDoNotJoin) {
  const double e = 1e-4;
  const Mesh m = Concat({MakeBoxWithoutFace({0, 0, 0}, {1, 1, 1}, BoxFace::kMaxZ),
                         MakeBoxWithoutFace({1 + e, 1 + e, 1 + e}, {2, 2, 2}, BoxFace::kMinZ)});
  const PreparedMesh p = Prep(m, Grouping::kAdaptive, 1e-3);
  EXPECT_EQ(p.components, 2u);
  EXPECT_EQ(p.groups.size(), 2u);
}

TEST(MeshPrepTest, OpenPieceNeverJoinsClosedNeighbour) {
  // The open tray's rim lies on the closed box's top face edges.
  const Mesh m = Concat({MakeBoxWithoutFace({0, 0, 0}, {1, 1, 0.5}, BoxFace::kMaxZ),
                         MakeBox({0, 0, 0.5 + 1e-5}, {1, 1, 1})});
  const PreparedMesh p = Prep(m, Grouping::kAdaptive, 1e-3);
  ASSERT_EQ(p.groups.size(), 2u);
  EXPECT_FALSE(p.groups[0].closed);
  EXPECT_TRUE(p.groups[1].closed);
}

TEST(MeshPrepTest, SingleGroupingPutsEverythingInOneGroup) {
  const Mesh closed = Concat({MakeUvSphere({0, 0, 0}, 1, 12, 6), MakeBox({5, 5, 5}, {6, 6, 6})});
  PreparedMesh p = Prep(closed, Grouping::kSingle);
  EXPECT_EQ(p.components, 2u);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_TRUE(p.groups[0].closed);
  EXPECT_EQ(p.groups[0].bounds.max, glm::dvec3(6, 6, 6));

  const Mesh mixed = Concat({closed, MakeBoxWithoutFace({9, 9, 9}, {10, 10, 10}, BoxFace::kMaxX)});
  p = Prep(mixed, Grouping::kSingle);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_FALSE(p.groups[0].closed);
}

TEST(MeshPrepTest, GroupsAreContiguousInFirstTriangleOrderAndKeepWinding) {
  // Triangles of two boxes interleaved, the second box first.
  const Mesh a = MakeBox({10, 0, 0}, {11, 1, 1});
  const Mesh b = MakeBox({0, 0, 0}, {2, 2, 2});
  Mesh m;
  m.positions = a.positions;
  m.positions.insert(m.positions.end(), b.positions.begin(), b.positions.end());
  for (size_t i = 0; i < 12; ++i) {
    m.triangles.push_back(b.triangles[i] + 8u);
    m.triangles.push_back(a.triangles[i]);
  }
  const PreparedMesh p = Prep(m, Grouping::kAdaptive, 0.1);
  ExpectWellFormed(p);
  ASSERT_EQ(p.groups.size(), 2u);
  EXPECT_EQ(p.groups[0].bounds.max, glm::dvec3(2, 2, 2));   // b came first
  EXPECT_EQ(p.groups[1].bounds.min, glm::dvec3(10, 0, 0));
  EXPECT_NEAR(SignedVolume(p, p.groups[0]), 8.0, 1e-6);     // outward winding kept
  EXPECT_NEAR(SignedVolume(p, p.groups[1]), 1.0, 1e-6);

  // Within a group the input order is kept, with each triangle's vertices in input order.
  for (uint32_t i = 0; i < 12; ++i)
    for (int c = 0; c < 3; ++c)
      EXPECT_EQ(p.positions[p.triangles[i][c]], b.positions[b.triangles[i][c]]);
}

TEST(MeshPrepTest, InconsistentOrientationIsKeptAsGiven) {
  Mesh m = MakeBox({0, 0, 0}, {1, 1, 1});
  std::swap(m.triangles[3].y, m.triangles[3].z);  // one flipped triangle
  const PreparedMesh p = Prep(m, Grouping::kComponents);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_TRUE(p.groups[0].closed);  // parity does not care about orientation
  for (int c = 0; c < 3; ++c)
    EXPECT_EQ(p.positions[p.triangles[3][c]], m.positions[m.triangles[3][c]]);
}

// A sheet of n x n tiles, each its own piece: no two neighbours (diagonal ones included) share
// a height, so nothing welds, but every seam is within 6e-5.
Mesh TiledSheet(int n) {
  Mesh m;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const float z = float((i * n + j) % 7) * 1e-5f;
      const uint32_t base = uint32_t(m.positions.size());
      m.positions.push_back({float(i), float(j), z});
      m.positions.push_back({float(i + 1), float(j), z});
      m.positions.push_back({float(i + 1), float(j + 1), z});
      m.positions.push_back({float(i), float(j + 1), z});
      m.triangles.push_back({base, base + 1, base + 2});
      m.triangles.push_back({base, base + 2, base + 3});
    }
  return m;
}

TEST(MeshPrepTest, AdaptiveJoinsManyTilesQuickly) {
  const auto start = std::chrono::steady_clock::now();
  const PreparedMesh p = Prep(TiledSheet(100), Grouping::kAdaptive, 1e-3);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(p.components, 10000u);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_FALSE(p.groups[0].closed);
  EXPECT_LT(seconds, 10.0);  // debug build; quadratic joining would take minutes
}

}  // namespace
}  // namespace voxel::gpu
