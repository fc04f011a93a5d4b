#include "client/lib/upload_encoding.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <glm/common.hpp>
#include <limits>
#include <string>
#include <vector>

#include "io/mesh_loading.h"
#include "io/draco_decoding.h"
#include "io/draco_encoding.h"
#include "tests/support/shapes.h"
#include "gpu/mesh_prep.h"

namespace voxel::client {
namespace {

const std::string kData = VOXEL_TEST_DATA;

Mesh Decode(const UploadEncoding& encoding) {
  StatusOr<Mesh> mesh = io::DecodeDracoMesh(reinterpret_cast<const uint8_t*>(encoding.draco.data()),
                                        encoding.draco.size());
  EXPECT_TRUE(mesh.ok()) << mesh.status().ToString();
  return mesh.ok() ? std::move(mesh).value() : Mesh{};
}

UploadEncoding EncodeOk(const Mesh& mesh, const UploadEncodingOptions& options) {
  StatusOr<UploadEncoding> encoding = EncodeForUpload(mesh, options);
  EXPECT_TRUE(encoding.ok()) << encoding.status().ToString();
  return encoding.ok() ? std::move(encoding).value() : UploadEncoding{};
}

// What the engine sees: triangles in, triangles kept, components.
struct EngineView {
  size_t triangles, kept, components;
  bool operator==(const EngineView&) const = default;
};

EngineView ViewOf(const Mesh& mesh) {
  const gpu::PreparedMesh p = gpu::PrepareMesh(mesh, {.grouping = gpu::Grouping::kComponents});
  return {mesh.triangles.size(), p.triangles.size(), p.groups.size()};
}

double Extent(const Mesh& mesh) {
  const glm::dvec3 size = TriangleBounds(mesh).Size();
  return std::max({size.x, size.y, size.z});
}

// The largest coordinate distance from a corner of `from` to the nearest position of `to`
// (brute force: the test meshes are small). Encoders may reorder vertices and faces, so this
// is what can be checked from outside: both directions bound the error the encoding reports.
double NearestError(const Mesh& from, const Mesh& to) {
  double worst = 0.0;
  for (const glm::uvec3& t : from.triangles)
    for (int c = 0; c < 3; ++c) {
      const glm::dvec3 p(from.positions[t[c]]);
      double best = std::numeric_limits<double>::infinity();
      for (const glm::vec3& q : to.positions) {
        const glm::dvec3 d = glm::abs(p - glm::dvec3(q));
        best = std::min(best, std::max({d.x, d.y, d.z}));
      }
      worst = std::max(worst, best);
    }
  return worst;
}

void ExpectErrorWithin(const Mesh& in, const Mesh& out, double error) {
  EXPECT_LE(NearestError(in, out), error);
  EXPECT_LE(NearestError(out, in), error);
}

using Corners = std::array<uint32_t, 9>;

// Triangles as the bits of their corners, each rotated to start at its smallest corner.
std::vector<Corners> TriangleBits(const Mesh& mesh) {
  std::vector<Corners> out;
  for (const glm::uvec3& t : mesh.triangles) {
    std::array<std::array<uint32_t, 3>, 3> c;
    for (int i = 0; i < 3; ++i) std::memcpy(c[i].data(), &mesh.positions[t[i]], 12);
    const int first = int(std::min_element(c.begin(), c.end()) - c.begin());
    Corners corners;
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) corners[3 * i + k] = c[(first + i) % 3][k];
    out.push_back(corners);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// A unit box, an icosphere inside it (so that quantizing pays), and two cubes 1e-4 wide, 1e-6
// apart, at 0.25: 11 bits (step 1/2047) collapse each tiny cube to a point, 16 bits (step
// 1/65535) put the facing sides of the two cubes on one grid plane, which joins them.
Mesh BoxWithTwoCloseTinyCubes() {
  Mesh mesh = MakeBox(glm::dvec3(0.0), glm::dvec3(1.0));
  AppendMesh(mesh, MakeIcosphere(glm::dvec3(0.5), 0.3, 4));
  const double a = 0.25, size = 1e-4, gap = 1e-6;
  AppendMesh(mesh, MakeBox(glm::dvec3(a), glm::dvec3(a + size, a + size, a + size)));
  AppendMesh(mesh, MakeBox(glm::dvec3(a + size + gap, a, a),
                           glm::dvec3(a + 2 * size + gap, a + size, a + size)));
  return mesh;
}

TEST(UploadEncodingTest, ExactModeRoundTripsPositionsBitExactly) {
  // Coordinates no quantization grid holds: irrational radius, off-origin centre.
  Mesh mesh = MakeUvSphere(glm::dvec3(1e3 / 3, -7.1, 1e-3), std::sqrt(2.0), 17, 9);
  AppendMesh(mesh, Unweld(MakeTorus(glm::dvec3(-1e-7), 0.3, 0.1, 7, 5)));
  const UploadEncoding encoding = EncodeOk(mesh, {.position_bits = 0});
  EXPECT_EQ(encoding.position_bits, 0);
  EXPECT_EQ(encoding.max_error, 0.0);
  EXPECT_EQ(encoding.exact_bytes, encoding.draco.size());
  EXPECT_EQ(TriangleBits(Decode(encoding)), TriangleBits(mesh));
}

TEST(UploadEncodingTest, ExactModeKeepsDegenerateFaces) {
  // Edgebreaker would drop these; the server counts them, so the upload must carry them.
  Mesh mesh = MakeIcosphere(glm::dvec3(0.0), 1.0, 2);
  mesh.triangles.emplace_back(0, 0, 1);
  mesh.triangles.emplace_back(2, 3, 2);
  const UploadEncoding encoding = EncodeOk(mesh, {.position_bits = 0});
  const Mesh decoded = Decode(encoding);
  EXPECT_EQ(ViewOf(decoded), ViewOf(mesh));
  EXPECT_EQ(TriangleBits(decoded), TriangleBits(mesh));
  EXPECT_EQ(ViewOf(Decode(EncodeOk(mesh, {}))), ViewOf(mesh));  // and so does automatic
}

TEST(UploadEncodingTest, AutomaticKeepsCloseSeparatePartsApart) {
  const Mesh mesh = BoxWithTwoCloseTinyCubes();
  const EngineView in = ViewOf(mesh);
  ASSERT_EQ(in.components, 4u);
  const UploadEncoding encoding = EncodeOk(mesh, {});
  EXPECT_EQ(ViewOf(Decode(encoding)), in);
  // Quantized, yet with more bits than Draco's default and our starting point.
  EXPECT_GT(encoding.position_bits, 16);
  EXPECT_LE(encoding.position_bits, 30);
  EXPECT_LT(encoding.draco.size(), encoding.exact_bytes);
}

TEST(UploadEncodingTest, ForcedBitsThatMergePartsFailNamingTheChange) {
  const Mesh mesh = BoxWithTwoCloseTinyCubes();
  StatusOr<UploadEncoding> eleven = EncodeForUpload(mesh, {.position_bits = 11});
  ASSERT_FALSE(eleven.ok());
  EXPECT_EQ(eleven.status().code(), StatusCode::kFailedPrecondition);
  const std::string& message = eleven.status().message();
  EXPECT_NE(message.find("position_bits=11"), std::string::npos) << message;
  EXPECT_NE(message.find("non-degenerate faces become"), std::string::npos) << message;
  EXPECT_NE(message.find("4 connected components become"), std::string::npos) << message;
  EXPECT_NE(message.find("or 0 for exact"), std::string::npos) << message;

  // At 16 bits every face survives, but the two tiny cubes touch.
  StatusOr<UploadEncoding> sixteen = EncodeForUpload(mesh, {.position_bits = 16});
  ASSERT_FALSE(sixteen.ok());
  EXPECT_NE(sixteen.status().message().find("4 connected components become 3"), std::string::npos)
      << sixteen.status().message();
}

TEST(UploadEncodingTest, AutomaticOnAnOrdinaryMeshMeetsTheErrorBoundAndIsSmaller) {
  const Mesh mesh = MakeUvSphere(glm::dvec3(0.0), 1.0, 64, 32);
  const double bound = Extent(mesh) / 1000;
  const UploadEncoding encoding = EncodeOk(mesh, {.max_error = bound});
  EXPECT_GE(encoding.position_bits, 11);
  EXPECT_LT(encoding.position_bits, 30);
  EXPECT_LT(encoding.max_error, bound);
  EXPECT_GT(encoding.max_error, 0.0);
  EXPECT_LT(encoding.draco.size(), encoding.exact_bytes);
  const Mesh decoded = Decode(encoding);
  EXPECT_EQ(ViewOf(decoded), ViewOf(mesh));
  ExpectErrorWithin(mesh, decoded, encoding.max_error);  // what it reports is true
}

TEST(UploadEncodingTest, TighterBoundsTakeMoreBits) {
  const Mesh mesh = MakeIcosphere(glm::dvec3(0.0), 1.0, 3);
  int previous = 0;
  for (double bound : {1e-2, 1e-4, 1e-6}) {
    SCOPED_TRACE(bound);
    const UploadEncoding encoding = EncodeOk(mesh, {.max_error = bound});
    if (encoding.position_bits == 0) continue;  // exact was smaller: fine, and always in bound
    EXPECT_LT(encoding.max_error, bound);
    EXPECT_GE(encoding.position_bits, previous);
    previous = encoding.position_bits;
  }
}

TEST(UploadEncodingTest, RealMeshesKeepTheirFacesAndComponents) {
  for (const char* name : {"bunny.obj", "teapot.obj", "spider.obj", "test_nm.obj", "car.obj"}) {
    SCOPED_TRACE(name);
    StatusOr<Mesh> mesh = io::LoadMesh(kData + "/" + name);
    ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
    // A tenth of a voxel on a 256-voxel grid over the longest side.
    const double bound = Extent(*mesh) / 2560;
    const UploadEncoding encoding = EncodeOk(*mesh, {.max_error = bound});
    const Mesh decoded = Decode(encoding);
    EXPECT_EQ(ViewOf(decoded), ViewOf(*mesh));
    ExpectErrorWithin(*mesh, decoded, encoding.max_error);
    EXPECT_LT(encoding.max_error, bound);
    EXPECT_LE(encoding.draco.size(), encoding.exact_bytes);
    // Shown in the test log: which bits the search chose and what it saved.
    std::printf(
        "[ upload   ] %-12s bits %2d, %6zu bytes (exact %6zu), max error %.3g (bound %.3g)\n", name,
        encoding.position_bits, encoding.draco.size(), encoding.exact_bytes, encoding.max_error,
        bound);
  }
}

TEST(UploadEncodingTest, UsesTheSmallerEdgebreakerEncodingWhenItKeepsTheShape) {
  StatusOr<Mesh> bunny = io::LoadMesh(kData + "/bunny.obj");
  ASSERT_TRUE(bunny.ok());
  const UploadEncoding encoding = EncodeOk(*bunny, {.position_bits = 14});
  StatusOr<std::string> sequential =
      io::EncodeDracoMesh(*bunny, {.sequential = true, .quantization_bits = 14});
  ASSERT_TRUE(sequential.ok());
  EXPECT_LT(encoding.draco.size(), sequential->size() / 2);
  EXPECT_EQ(ViewOf(Decode(encoding)), ViewOf(*bunny));
}

TEST(UploadEncodingTest, ForcedBitsThatKeepTheMeshAreUsedAsAsked) {
  const Mesh mesh = MakeUvSphere(glm::dvec3(0.0), 1.0, 32, 16);
  const UploadEncoding encoding = EncodeOk(mesh, {.position_bits = 14, .max_error = 1e-12});
  EXPECT_EQ(encoding.position_bits, 14);  // the bound is measured against, not enforced
  EXPECT_GT(encoding.max_error, 1e-12);
  EXPECT_GT(encoding.exact_bytes, 0u);
  EXPECT_EQ(ViewOf(Decode(encoding)), ViewOf(mesh));
}

TEST(UploadEncodingTest, OutOfRangeBitsAndIndicesAreInvalidArguments) {
  const Mesh cube = MakeBox(glm::dvec3(0.0), glm::dvec3(1.0));
  for (int bits : {-2, 31, 1000}) {
    StatusOr<UploadEncoding> encoding = EncodeForUpload(cube, {.position_bits = bits});
    ASSERT_FALSE(encoding.ok()) << bits;
    EXPECT_EQ(encoding.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(encoding.status().message().find("position_bits"), std::string::npos);
  }
  Mesh broken = cube;
  broken.triangles[3].y = 8;
  EXPECT_EQ(EncodeForUpload(broken, {}).status().code(), StatusCode::kInvalidArgument);
}

TEST(UploadEncodingTest, NonFinitePositionsStayExactOrFailWhenBitsAreForced) {
  Mesh mesh = MakeBox(glm::dvec3(0.0), glm::dvec3(1.0));
  mesh.positions[5].y = std::numeric_limits<float>::infinity();
  const UploadEncoding automatic = EncodeOk(mesh, {});
  EXPECT_EQ(automatic.position_bits, 0);
  EXPECT_EQ(Decode(automatic).positions.size(), 8u);
  StatusOr<UploadEncoding> forced = EncodeForUpload(mesh, {.position_bits = 20});
  ASSERT_FALSE(forced.ok());
  EXPECT_EQ(forced.status().code(), StatusCode::kFailedPrecondition);
}

TEST(UploadEncodingTest, MeshWithoutTrianglesIsSentExact) {
  const UploadEncoding encoding = EncodeOk(Mesh{}, {.position_bits = 12});
  EXPECT_EQ(encoding.position_bits, 0);
  EXPECT_FALSE(encoding.draco.empty());
}

}  // namespace
}  // namespace voxel::client
