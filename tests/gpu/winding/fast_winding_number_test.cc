#include "gpu/winding/fast_winding_number.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <future>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "common/mesh.h"
#include "io/mesh_loading.h"
#include "tests/support/shapes.h"

namespace voxel::gpu {
namespace {

using namespace std::chrono_literals;

// What the header documents, on every mesh below: max |fast - exact| with the defaults
// (beta 2, order 3) and with beta 3.
constexpr double kDocumentedBound = 1e-2;
constexpr double kBeta3Bound = 2e-3;

struct Soup {
  std::vector<glm::dvec3> positions;
  std::vector<glm::uvec3> triangles;
};

Soup ToSoup(const Mesh& mesh) {
  Soup s;
  for (const glm::vec3& p : mesh.positions) s.positions.emplace_back(p);
  s.triangles = mesh.triangles;
  return s;
}

Soup LoadSoup(const std::string& path) {
  StatusOr<Mesh> mesh = io::LoadMesh(path);
  if (!mesh.ok()) {
    ADD_FAILURE() << path << ": " << mesh.status().ToString();
    return {};
  }
  return ToSoup(*mesh);
}

std::unique_ptr<FastWindingNumber> Build(const Soup& s, const WindingOptions& options = {}) {
  StatusOr<std::unique_ptr<FastWindingNumber>> fwn =
      FastWindingNumber::Create(s.positions, s.triangles, options);
  if (!fwn.ok()) {
    ADD_FAILURE() << fwn.status().ToString();
    return nullptr;
  }
  return std::move(fwn).value();
}

double Exact(const Soup& s, const glm::dvec3& p) {
  return ExactWindingNumber(s.positions, s.triangles, p);
}

// Half uniform in the mesh's box grown by a quarter of its size on every side (inside, outside,
// far), half near the surface: on random triangles, off them along the normal by 1e-2, 1e-4 and
// 1e-6 of the box diagonal, both sides.
std::vector<glm::dvec3> SamplePoints(const Soup& s, size_t count, uint64_t seed) {
  Box3 box;
  for (const glm::uvec3& t : s.triangles)
    for (int k = 0; k < 3; ++k) box.Extend(s.positions[t[k]]);
  const glm::dvec3 size = box.Size();
  const double diagonal = glm::length(size);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<glm::dvec3> points;
  for (size_t i = 0; i < count / 2; ++i)
    points.push_back(box.min - 0.25 * size +
                     1.5 * size * glm::dvec3(unit(rng), unit(rng), unit(rng)));
  std::uniform_int_distribution<size_t> pick(0, s.triangles.size() - 1);
  const double offsets[] = {1e-2, -1e-2, 1e-4, -1e-4, 1e-6, -1e-6};
  for (size_t i = 0; points.size() < count; ++i) {
    const glm::uvec3 t = s.triangles[pick(rng)];
    const glm::dvec3 a = s.positions[t.x], b = s.positions[t.y], c = s.positions[t.z];
    const glm::dvec3 n = glm::cross(b - a, c - a);
    if (glm::length(n) == 0.0) continue;
    double u = unit(rng), v = unit(rng);
    if (u + v > 1.0) u = 1.0 - u, v = 1.0 - v;
    points.push_back(a + u * (b - a) + v * (c - a) + offsets[i % 6] * diagonal * glm::normalize(n));
  }
  return points;
}

double MaxError(const FastWindingNumber& fwn, const Soup& s,
                const std::vector<glm::dvec3>& points) {
  double worst = 0.0;
  for (const glm::dvec3& p : points) {
    const double fast = fwn.Evaluate(p);
    EXPECT_TRUE(std::isfinite(fast)) << p.x << " " << p.y << " " << p.z;
    worst = std::max(worst, std::abs(fast - Exact(s, p)));
  }
  return worst;
}

Soup UpperHemisphere(uint32_t segments, uint32_t rings) {
  const Mesh sphere = MakeUvSphere(glm::dvec3(0.0), 1.0, segments, rings);
  Soup s = ToSoup(sphere);
  std::vector<glm::uvec3> upper;
  for (const glm::uvec3& t : s.triangles)
    if (s.positions[t.x].z + s.positions[t.y].z + s.positions[t.z].z > 0.0) upper.push_back(t);
  s.triangles = upper;
  return s;
}

Soup TwoOverlappingSpheres() {
  Mesh mesh = MakeIcosphere(glm::dvec3(-0.5, 0, 0), 1.0, 3);
  AppendMesh(mesh, MakeIcosphere(glm::dvec3(0.5, 0, 0), 1.0, 3));
  return ToSoup(mesh);
}

TEST(FastWindingNumberTest, ClosedSpheresAreOneInsideAndZeroOutside) {
  for (const Soup& s : {ToSoup(MakeIcosphere(glm::dvec3(0.0), 1.0, 3)),
                        ToSoup(MakeUvSphere(glm::dvec3(0.0), 1.0, 48, 24))}) {
    auto fwn = Build(s);
    ASSERT_TRUE(fwn);
    std::mt19937_64 rng(7);
    std::normal_distribution<double> normal;
    for (int i = 0; i < 200; ++i) {
      const glm::dvec3 dir = glm::normalize(glm::dvec3(normal(rng), normal(rng), normal(rng)));
      for (const double radius : {0.0, 0.3, 0.8}) {
        EXPECT_NEAR(Exact(s, radius * dir), 1.0, 1e-9);
        EXPECT_NEAR(fwn->Evaluate(radius * dir), 1.0, kDocumentedBound);
      }
      for (const double radius : {1.2, 3.0, 100.0}) {
        EXPECT_NEAR(Exact(s, radius * dir), 0.0, 1e-9);
        EXPECT_NEAR(fwn->Evaluate(radius * dir), 0.0, kDocumentedBound);
      }
    }
  }
}

// The upper unit hemisphere (outward normals) closed by the unit disk at z = 0 (normal -z) is the
// half ball: w_hemisphere = w_half_ball - w_disk. On the axis, the disk subtends
// 2 pi (1 - |h| / sqrt(1 + h^2)), seen from its back (positive) above it and from its front below.
TEST(FastWindingNumberTest, OpenHemisphereOnItsAxisMatchesTheClosedForm) {
  const Soup s = UpperHemisphere(256, 128);
  auto fwn = Build(s);
  ASSERT_TRUE(fwn);
  for (const double h : {-5.0, -1.0, -0.5, -0.1, 0.1, 0.5, 0.9, 1.1, 2.0, 5.0}) {
    const double half_ball = h > 0.0 && h < 1.0 ? 1.0 : 0.0;
    const double disk = std::copysign(0.5 * (1.0 - std::abs(h) / std::sqrt(1.0 + h * h)), h);
    const double expected = half_ball - disk;
    // The 256-gon's area is 1e-4 short of the circle's: the polygonal hemisphere differs by less.
    EXPECT_NEAR(Exact(s, {0, 0, h}), expected, 1e-4) << "h = " << h;
    EXPECT_NEAR(fwn->Evaluate({0, 0, h}), expected, 1e-4 + kDocumentedBound) << "h = " << h;
  }
  // Seen from its center the hemisphere is half of the sphere, from below its inside.
  EXPECT_NEAR(fwn->Evaluate({0, 0, 1e-9}), 0.5, kDocumentedBound);
  EXPECT_GT(fwn->Evaluate({0, 0, -0.5}), 0.0);
  EXPECT_LT(fwn->Evaluate({0, 0, 2.0}), 0.0);
}

// Counter-clockwise seen from outside = the normal (b - a) x (c - a) points outward; a point
// behind the triangle (inside) sees a positive solid angle.
TEST(FastWindingNumberTest, SingleTriangleFollowsTheOutwardCounterClockwiseConvention) {
  const glm::dvec3 a(1, 0, 0), b(0, 1, 0), c(0, 0, 1);  // normal (1, 1, 1)
  // Seen from the origin it covers one octant of the sphere: 4 pi / 8.
  EXPECT_NEAR(TriangleSolidAngle(a, b, c, glm::dvec3(0.0)), std::numbers::pi / 2.0, 1e-12);
  EXPECT_NEAR(TriangleSolidAngle(a, c, b, glm::dvec3(0.0)), -std::numbers::pi / 2.0, 1e-12);
  const Soup one{{a, b, c}, {{0, 1, 2}}};
  auto fwn = Build(one);
  ASSERT_TRUE(fwn);
  EXPECT_NEAR(Exact(one, glm::dvec3(0.0)), 0.125, 1e-12);
  EXPECT_NEAR(fwn->Evaluate(glm::dvec3(0.0)), 0.125, 1e-12);  // near: exact leaf
  // Just behind the centroid it fills half the view (+1/2), just in front -1/2; in its plane
  // outside it, nothing.
  const glm::dvec3 centroid = (a + b + c) / 3.0, n = glm::normalize(glm::dvec3(1.0));
  EXPECT_NEAR(Exact(one, centroid - 1e-9 * n), 0.5, 1e-6);
  EXPECT_NEAR(Exact(one, centroid + 1e-9 * n), -0.5, 1e-6);
  EXPECT_NEAR(Exact(one, glm::dvec3(2, -1, 0)), 0.0, 1e-12);
  // Far away the expansion takes over and still has the sign: in front, negative.
  EXPECT_LT(fwn->Evaluate(centroid + 50.0 * n), 0.0);
  EXPECT_NEAR(fwn->Evaluate(centroid + 50.0 * n), Exact(one, centroid + 50.0 * n), 1e-9);

  // A regular tetrahedron seen from its center: each face a quarter of the sphere (symmetry).
  const Soup tet{{{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}},
                 {{0, 1, 2}, {0, 3, 1}, {0, 2, 3}, {1, 3, 2}}};
  for (const glm::uvec3& t : tet.triangles)
    EXPECT_NEAR(TriangleSolidAngle(tet.positions[t.x], tet.positions[t.y], tet.positions[t.z],
                                   glm::dvec3(0.0)),
                std::numbers::pi, 1e-12);
  EXPECT_NEAR(Exact(tet, glm::dvec3(0.0)), 1.0, 1e-12);
}

// Both documented configurations against the exact sum on the same points.
void ExpectFastNearExact(const std::string& name, const Soup& s, size_t points = 400) {
  ASSERT_FALSE(s.triangles.empty()) << name;
  const std::vector<glm::dvec3> samples = SamplePoints(s, points, 1234);
  for (const auto& [beta, bound] :
       {std::pair{2.0, kDocumentedBound}, std::pair{3.0, kBeta3Bound}}) {
    WindingOptions options;
    options.beta = beta;
    auto fwn = Build(s, options);
    ASSERT_TRUE(fwn) << name;
    const double error = MaxError(*fwn, s, samples);
    EXPECT_LE(error, bound) << name << " at beta " << beta;
    std::printf("  %s: %zu triangles, %zu nodes, beta %.0f: max |fast - exact| = %.3g\n",
                name.c_str(), s.triangles.size(), fwn->node_count(), beta, error);
  }
}

TEST(FastWindingNumberTest, FastIsWithinTheBoundOfExactOnOpenClosedAndMultiPartMeshes) {
  ExpectFastNearExact("hemisphere (open)", UpperHemisphere(64, 32));
  ExpectFastNearExact("icosphere (closed)", ToSoup(MakeIcosphere(glm::dvec3(0.0), 1.0, 4)));
  ExpectFastNearExact("torus (closed)", ToSoup(MakeTorus(glm::dvec3(0.0), 1.0, 0.3, 64, 24)));
  ExpectFastNearExact("two overlapping spheres", TwoOverlappingSpheres());
  ExpectFastNearExact("open box",
                      ToSoup(MakeBoxWithoutFace(glm::dvec3(0.0), glm::dvec3(1.0), BoxFace::kMaxZ)));
}

TEST(FastWindingNumberTest, OverlappingClosedSpheresAddUp) {
  const Soup s = TwoOverlappingSpheres();
  auto fwn = Build(s);
  ASSERT_TRUE(fwn);
  for (const auto& [p, w] : std::vector<std::pair<glm::dvec3, double>>{{{0, 0, 0}, 2.0},
                                                                       {{0, 0.5, 0.2}, 2.0},
                                                                       {{-1.2, 0, 0}, 1.0},
                                                                       {{1.2, 0, 0}, 1.0},
                                                                       {{3, 0, 0}, 0.0},
                                                                       {{0, 2, 0}, 0.0}}) {
    EXPECT_NEAR(Exact(s, p), w, 1e-9);
    EXPECT_NEAR(fwn->Evaluate(p), w, kDocumentedBound);
  }
}

TEST(FastWindingNumberTest, FastIsWithinTheBoundOfExactOnTheBundledMeshes) {
  for (const char* file : {"bunny.obj", "spider.obj", "test_nm.obj", "teapot.obj", "car.obj"})
    ExpectFastNearExact(file, LoadSoup(std::string(VOXEL_TEST_DATA) + "/" + file));
}

// ../shared/data/meshes beside the checkout (CI has it; a user's machine may not).
TEST(FastWindingNumberTest, FastIsWithinTheBoundOfExactOnSharedBunZipper) {
  const std::filesystem::path file = std::filesystem::path(VOXEL_SOURCE_DIR).parent_path() /
                                     "shared" / "data" / "meshes" / "bun_zipper.obj";
  if (!std::filesystem::exists(file)) GTEST_SKIP() << "no " << file;
  ExpectFastNearExact("bun_zipper.obj", LoadSoup(file.string()), 200);
}

TEST(FastWindingNumberTest, HigherOrderAndLargerBetaAreMoreAccurate) {
  const Soup s = LoadSoup(std::string(VOXEL_TEST_DATA) + "/bunny.obj");
  const std::vector<glm::dvec3> points = SamplePoints(s, 300, 99);
  auto error = [&](int order, double beta) {
    WindingOptions options;
    options.order = order;
    options.beta = beta;
    auto fwn = Build(s, options);
    return fwn ? MaxError(*fwn, s, points) : 1.0;
  };
  const double dipole = error(0, 2.0), first = error(1, 2.0), second = error(2, 2.0),
               third = error(3, 2.0);
  EXPECT_LT(third, second);
  EXPECT_LT(second, first);
  EXPECT_LT(first, dipole);
  EXPECT_LT(error(3, 3.0), third);
  EXPECT_LT(error(3, 4.0), error(3, 3.0));
}

// The tree's float centers and radii are exact for the moments taken about them, so a mesh far
// from the origin and other leaf sizes keep the bound.
TEST(FastWindingNumberTest, OffsetMeshesAndOtherLeafSizesKeepTheBound) {
  Soup s = LoadSoup(std::string(VOXEL_TEST_DATA) + "/spider.obj");
  for (glm::dvec3& p : s.positions) p += glm::dvec3(1e4, -2e4, 3e4);
  const std::vector<glm::dvec3> points = SamplePoints(s, 300, 11);
  for (const uint32_t leaf : {1u, 3u, 8u, 64u, 100000u}) {
    WindingOptions options;
    options.leaf_triangles = leaf;
    auto fwn = Build(s, options);
    ASSERT_TRUE(fwn);
    EXPECT_LE(MaxError(*fwn, s, points), kDocumentedBound) << "leaf " << leaf;
  }
}

TEST(FastWindingNumberTest, NoTrianglesGiveZero) {
  const Soup empty{{{0, 0, 0}, {1, 0, 0}}, {}};
  auto fwn = Build(empty);
  ASSERT_TRUE(fwn);
  EXPECT_EQ(fwn->Evaluate({0, 0, 0}), 0.0);
  EXPECT_EQ(fwn->node_count(), 0u);
  EXPECT_EQ(Exact(empty, {0.5, 0, 0}), 0.0);
  std::vector<double> out(3, -1.0);
  const std::vector<glm::dvec3> points(3, glm::dvec3(0.25));
  fwn->EvaluateBatch(points, out, 2);
  EXPECT_EQ(out, std::vector<double>(3, 0.0));
}

TEST(FastWindingNumberTest, ZeroAreaTrianglesContributeNothing) {
  Soup sphere = ToSoup(MakeIcosphere(glm::dvec3(0.0), 1.0, 2));
  const size_t kept = sphere.triangles.size();
  const uint32_t base = uint32_t(sphere.positions.size());
  sphere.positions.insert(sphere.positions.end(), {{0, 0, 0}, {0.5, 0, 0}, {2, 0, 0}, {0, 3, 0}});
  sphere.triangles.push_back({base, base + 1, base + 2});  // collinear through the center
  sphere.triangles.push_back({base, base, base + 3});      // repeated vertex
  sphere.triangles.push_back({0, 0, 0});                   // a point on the sphere
  auto fwn = Build(sphere);
  ASSERT_TRUE(fwn);
  EXPECT_EQ(fwn->triangle_count(), kept);
  EXPECT_EQ(fwn->dropped_triangles(), 3u);
  for (const glm::dvec3& p : {glm::dvec3(0.1, 0.2, 0.3), glm::dvec3(0.25, 0, 0),
                              glm::dvec3(1, 0, 0), glm::dvec3(0, 2, 0)}) {
    const double exact = Exact(sphere, p);
    EXPECT_TRUE(std::isfinite(exact));
    EXPECT_NEAR(fwn->Evaluate(p), exact, kDocumentedBound);
  }
  EXPECT_NEAR(fwn->Evaluate({0.1, 0.2, 0.3}), 1.0, kDocumentedBound);
  EXPECT_NEAR(fwn->Evaluate({0, 2, 0}), 0.0, kDocumentedBound);
  const Soup only_degenerate{{{0, 0, 0}, {1, 1, 1}, {2, 2, 2}}, {{0, 1, 2}, {1, 1, 2}}};
  auto flat = Build(only_degenerate);
  ASSERT_TRUE(flat);
  EXPECT_EQ(flat->Evaluate({1, 1, 1}), 0.0);
  EXPECT_EQ(flat->Evaluate({0, 1, 0}), 0.0);
  EXPECT_TRUE(std::isfinite(Exact(only_degenerate, {1, 1, 1})));
}

// On the surface w is undefined (it jumps there); the result must still be a number, and the
// fast one the exact one within the bound (near leaves are summed exactly).
TEST(FastWindingNumberTest, PointsOnVerticesEdgesAndFacesGiveFiniteValues) {
  const Soup s = ToSoup(MakeIcosphere(glm::dvec3(0.0), 1.0, 2));
  auto fwn = Build(s);
  ASSERT_TRUE(fwn);
  for (const glm::uvec3& t : s.triangles) {
    const glm::dvec3 a = s.positions[t.x], b = s.positions[t.y], c = s.positions[t.z];
    for (const glm::dvec3& p : {a, 0.5 * (a + b), (a + b + c) / 3.0}) {
      const double fast = fwn->Evaluate(p), exact = Exact(s, p);
      ASSERT_TRUE(std::isfinite(fast));
      ASSERT_TRUE(std::isfinite(exact));
      EXPECT_NEAR(fast, exact, kDocumentedBound);
    }
  }
  const Soup one{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}}};
  for (const glm::dvec3& p : {glm::dvec3(0, 0, 0), glm::dvec3(0.5, 0, 0), glm::dvec3(0.5, 0.5, 0),
                              glm::dvec3(0.2, 0.2, 0), glm::dvec3(2, 0, 0)})
    EXPECT_TRUE(std::isfinite(Exact(one, p)));
}

TEST(FastWindingNumberTest, BadInputIsInvalidArgument) {
  const std::vector<glm::dvec3> positions{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const std::vector<glm::uvec3> past{{0, 1, 2}, {0, 1, 3}};
  StatusOr<std::unique_ptr<FastWindingNumber>> r = FastWindingNumber::Create(positions, past);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("triangle 1"), std::string::npos) << r.status().ToString();

  std::vector<glm::dvec3> nan = positions;
  nan[2].y = std::nan("");
  r = FastWindingNumber::Create(nan, std::vector<glm::uvec3>{{0, 1, 2}});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  // A non-finite position no triangle uses is fine.
  nan.push_back({INFINITY, 0, 0});
  nan[2].y = 1.0;
  EXPECT_TRUE(FastWindingNumber::Create(nan, std::vector<glm::uvec3>{{0, 1, 2}}).ok());

  const std::vector<glm::uvec3> one{{0, 1, 2}};
  for (const WindingOptions& bad :
       {WindingOptions{.beta = 1.0}, WindingOptions{.beta = NAN}, WindingOptions{.order = 4},
        WindingOptions{.order = -1}, WindingOptions{.leaf_triangles = 0}}) {
    r = FastWindingNumber::Create(positions, one, bad);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  }
}

TEST(FastWindingNumberTest, FloatPositionsGiveTheSameTree) {
  const Mesh mesh = MakeTorus(glm::dvec3(0.0), 1.0, 0.3, 32, 12);
  const Soup s = ToSoup(mesh);
  StatusOr<std::unique_ptr<FastWindingNumber>> from_float =
      FastWindingNumber::Create(std::span<const glm::vec3>(mesh.positions), mesh.triangles);
  ASSERT_TRUE(from_float.ok());
  auto from_double = Build(s);
  ASSERT_TRUE(from_double);
  for (const glm::dvec3& p : SamplePoints(s, 100, 5))
    EXPECT_EQ((*from_float)->Evaluate(p), from_double->Evaluate(p));
}

// Evaluation is const and shares nothing but the counter: two threads at once, many times,
// give bit-identical answers to one thread, within a time bound.
TEST(FastWindingNumberTest, ConcurrentEvaluationGivesTheSameAnswers) {
  const Soup s = LoadSoup(std::string(VOXEL_TEST_DATA) + "/spider.obj");
  auto fwn = Build(s);
  ASSERT_TRUE(fwn);
  const std::vector<glm::dvec3> points = SamplePoints(s, 2000, 42);
  std::vector<double> reference;
  for (const glm::dvec3& p : points) reference.push_back(fwn->Evaluate(p));

  constexpr int kRounds = 5;
  auto worker = [&] {
    size_t mismatches = 0;
    for (int round = 0; round < kRounds; ++round)
      for (size_t i = 0; i < points.size(); ++i)
        mismatches += fwn->Evaluate(points[i]) != reference[i];
    return mismatches;
  };
  std::future<size_t> first = std::async(std::launch::async, worker);
  std::future<size_t> second = std::async(std::launch::async, worker);
  ASSERT_EQ(first.wait_for(60s), std::future_status::ready);
  ASSERT_EQ(second.wait_for(60s), std::future_status::ready);
  EXPECT_EQ(first.get(), 0u);
  EXPECT_EQ(second.get(), 0u);

  for (int round = 0; round < kRounds; ++round) {
    std::vector<double> batched(points.size());
    fwn->EvaluateBatch(points, batched, 2);
    EXPECT_EQ(batched, reference);
  }
  EXPECT_EQ(fwn->evaluations(), points.size() * (1 + 2 * kRounds + kRounds));
}

}  // namespace
}  // namespace voxel::gpu
