#include "tests/support/shapes.h"

#include <map>
#include <utility>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

namespace voxel {
namespace {

double SignedVolume(const Mesh& m) {
  double v = 0.0;
  for (const glm::uvec3& t : m.triangles) {
    const glm::dvec3 a(m.positions[t.x]), b(m.positions[t.y]), c(m.positions[t.z]);
    v += glm::dot(a, glm::cross(b, c));
  }
  return v / 6.0;
}

// Closed and consistently oriented: each directed edge once, its reverse once.
bool EveryEdgeUsedTwiceOppositely(const Mesh& m) {
  std::map<std::pair<uint32_t, uint32_t>, int> directed;
  for (const glm::uvec3& t : m.triangles)
    for (int c = 0; c < 3; ++c) ++directed[{t[c], t[(c + 1) % 3]}];
  for (const auto& [edge, count] : directed) {
    if (count != 1) return false;
    auto reverse = directed.find({edge.second, edge.first});
    if (reverse == directed.end() || reverse->second != 1) return false;
  }
  return !directed.empty();
}

TEST(ShapesTest, BoxHasTwelveTrianglesAndAnalyticVolume) {
  const Mesh box = MakeBox({-1, 0, 2}, {3, 2, 2.5});
  EXPECT_EQ(box.positions.size(), 8u);
  EXPECT_EQ(box.triangles.size(), 12u);
  EXPECT_NEAR(SignedVolume(box), 4.0 * 2.0 * 0.5, 1e-6);
  EXPECT_TRUE(EveryEdgeUsedTwiceOppositely(box));
}

TEST(ShapesTest, BoxFaceTrianglesFaceOutward) {
  const Mesh box = MakeBox({0, 0, 0}, {1, 1, 1});
  for (int f = 0; f < 6; ++f) {
    glm::dvec3 outward(0.0);
    outward[f / 2] = f % 2 ? 1.0 : -1.0;
    for (int k = 0; k < 2; ++k) {
      const glm::uvec3 t = box.triangles[2 * f + k];
      const glm::dvec3 a(box.positions[t.x]), b(box.positions[t.y]), c(box.positions[t.z]);
      EXPECT_EQ(glm::normalize(glm::cross(b - a, c - a)), outward) << "face " << f;
    }
  }
}

TEST(ShapesTest, BoxWithoutFaceIsOpenOnThatSide) {
  const Mesh open = MakeBoxWithoutFace({0, 0, 0}, {1, 1, 1}, BoxFace::kMaxZ);
  ASSERT_EQ(open.triangles.size(), 10u);
  EXPECT_FALSE(EveryEdgeUsedTwiceOppositely(open));
  for (const glm::uvec3& t : open.triangles) {
    const bool all_top = open.positions[t.x].z == 1.0f && open.positions[t.y].z == 1.0f &&
                         open.positions[t.z].z == 1.0f;
    EXPECT_FALSE(all_top);
  }
}

TEST(ShapesTest, UvSphereIsClosedOutwardAndNearItsVolume) {
  const Mesh s = MakeUvSphere({1, 2, 3}, 2.0, 48, 24);
  EXPECT_EQ(s.triangles.size(), 2u * 48 * 23);
  EXPECT_TRUE(EveryEdgeUsedTwiceOppositely(s));
  const double exact = 4.0 / 3.0 * 3.14159265358979 * 8.0;
  EXPECT_GT(SignedVolume(s), 0.97 * exact);
  EXPECT_LT(SignedVolume(s), exact);  // inscribed polyhedron
  for (const glm::vec3& p : s.positions)
    EXPECT_NEAR(glm::length(glm::dvec3(p) - glm::dvec3(1, 2, 3)), 2.0, 1e-5);
}

TEST(ShapesTest, TorusIsClosedOutwardAndNearItsVolume) {
  const Mesh t = MakeTorus({0, 0, 1}, 3.0, 1.0, 64, 32);
  EXPECT_EQ(t.triangles.size(), 2u * 64 * 32);
  EXPECT_TRUE(EveryEdgeUsedTwiceOppositely(t));
  const double exact = 2.0 * 3.14159265358979 * 3.14159265358979 * 3.0 * 1.0;
  EXPECT_GT(SignedVolume(t), 0.97 * exact);
  EXPECT_LT(SignedVolume(t), 1.01 * exact);
}

TEST(ShapesTest, IcosphereIsClosedOutward) {
  const Mesh s = MakeIcosphere({0, 0, 0}, 1.0, 3);
  EXPECT_EQ(s.triangles.size(), 20u * 64);
  EXPECT_EQ(s.positions.size(), 10u * 64 + 2);  // Euler: V = F / 2 + 2
  EXPECT_TRUE(EveryEdgeUsedTwiceOppositely(s));
  EXPECT_GT(SignedVolume(s), 0.97 * 4.18879);
  EXPECT_LT(SignedVolume(s), 4.18879);
}

TEST(ShapesTest, AppendMeshOffsetsIndicesAndAddsVolumes) {
  Mesh m = MakeBox({0, 0, 0}, {1, 1, 1});
  AppendMesh(m, MakeBox({5, 0, 0}, {7, 1, 1}));
  ASSERT_EQ(m.positions.size(), 16u);
  ASSERT_EQ(m.triangles.size(), 24u);
  for (uint32_t i = 12; i < 24; ++i) {
    EXPECT_GE(m.triangles[i].x, 8u);
    EXPECT_GE(m.positions[m.triangles[i].x].x, 5.0f);
  }
  EXPECT_NEAR(SignedVolume(m), 3.0, 1e-6);
}

TEST(ShapesTest, UnweldGivesEachTriangleItsOwnVerticesWithSameGeometry) {
  const Mesh box = MakeBox({0, 0, 0}, {1, 2, 3});
  const Mesh soup = Unweld(box);
  EXPECT_EQ(soup.positions.size(), 36u);
  EXPECT_EQ(soup.triangles.size(), 12u);
  EXPECT_FALSE(EveryEdgeUsedTwiceOppositely(soup));
  EXPECT_NEAR(SignedVolume(soup), 6.0, 1e-6);
}

}  // namespace
}  // namespace voxel
