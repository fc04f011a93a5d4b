#include "io/mesh_loading.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <limits>
#include <string>
#include <vector>

#include "io/draco_decoding.h"
#include "tests/common/draco_test_util.h"
#include "draco/compression/encode.h"
#include "draco/core/encoder_buffer.h"
#include "draco/mesh/triangle_soup_mesh_builder.h"
#include "draco/point_cloud/point_cloud_builder.h"

namespace voxel::client {
namespace {

const std::string kData = VOXEL_TEST_DATA;

// A file in the test's temp directory, removed afterwards.
class TempFile {
 public:
  TempFile(const std::string& name, const std::string& contents)
      : path_(::testing::TempDir() + std::to_string(getpid()) + "_" + name) {
    std::ofstream(path_, std::ios::binary) << contents;
  }
  ~TempFile() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

Mesh ParseOk(const std::string& text) {
  StatusOr<Mesh> mesh = io::ParseObj(text, "test.obj");
  EXPECT_TRUE(mesh.ok()) << mesh.status().ToString();
  return mesh.ok() ? std::move(mesh).value() : Mesh{};
}

const char kSquare[] = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

TEST(ObjTest, AllCornerFormsGiveTheSameTriangle) {
  for (const char* face : {"f 1 2 3", "f 1/1 2/2 3/3", "f 1//1 2//2 3//3", "f 1/1/1 2/2/2 3/3/3",
                           "f 1/1 2//2 3/3/3"}) {
    SCOPED_TRACE(face);
    const Mesh mesh = ParseOk(std::string(kSquare) + face + "\n");
    ASSERT_EQ(mesh.triangles.size(), 1u);
    EXPECT_EQ(mesh.triangles[0], glm::uvec3(0, 1, 2));
  }
}

TEST(ObjTest, ReadsPositions) {
  const Mesh mesh = ParseOk("v 1.5 -2 3e2\nv +4 5 6 1.0\nv 7 8 9 0.1 0.2 0.3\nf 1 2 3\n");
  ASSERT_EQ(mesh.positions.size(), 3u);
  EXPECT_EQ(mesh.positions[0], glm::vec3(1.5f, -2.0f, 300.0f));
  EXPECT_EQ(mesh.positions[1], glm::vec3(4, 5, 6));  // w is ignored
  EXPECT_EQ(mesh.positions[2], glm::vec3(7, 8, 9));  // vertex colours are ignored
}

TEST(ObjTest, NegativeIndicesCountBackFromTheLastVertexRead) {
  const Mesh mesh =
      ParseOk("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 0 0 1\nf -4/1 -1//2 -2/3/4\n");
  ASSERT_EQ(mesh.triangles.size(), 2u);
  EXPECT_EQ(mesh.triangles[0], glm::uvec3(0, 1, 2));
  EXPECT_EQ(mesh.triangles[1], glm::uvec3(0, 3, 2));
}

TEST(ObjTest, PolygonsAreFanTriangulated) {
  const Mesh mesh = ParseOk(std::string(kSquare) + "v 0.5 1.5 0\nf 1 2 3 5 4\n");
  ASSERT_EQ(mesh.triangles.size(), 3u);
  EXPECT_EQ(mesh.triangles[0], glm::uvec3(0, 1, 2));
  EXPECT_EQ(mesh.triangles[1], glm::uvec3(0, 2, 4));
  EXPECT_EQ(mesh.triangles[2], glm::uvec3(0, 4, 3));
}

TEST(ObjTest, IgnoresOtherLinesCommentsAndCarriageReturns) {
  const Mesh mesh = ParseOk(
      "# comment\r\nmtllib x.mtl\r\no thing\r\ng group\r\nvt 0 0\r\nvn 0 0 1\r\n"
      "v 0 0 0 # trailing\r\n  v 1 0 0\r\n\tv 0 1 0\r\nusemtl m\r\ns off\r\nl 1 2\r\n"
      "f 1 2 3 # trailing\r\nf 1 2 3");  // no final newline
  EXPECT_EQ(mesh.positions.size(), 3u);
  EXPECT_EQ(mesh.triangles.size(), 2u);
}

TEST(ObjTest, AcceptsFacesBeforeTheirVertices) {
  const Mesh mesh = ParseOk("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
  EXPECT_EQ(mesh.triangles.size(), 1u);
}

void ExpectInvalid(const std::string& text, const std::string& needle) {
  SCOPED_TRACE(text);
  StatusOr<Mesh> mesh = io::ParseObj(text, "bad.obj");
  ASSERT_FALSE(mesh.ok());
  EXPECT_EQ(mesh.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(mesh.status().message().find(needle), std::string::npos) << mesh.status().message();
}

TEST(ObjTest, BadFacesAndIndicesNameTheFileAndLine) {
  const std::string v = kSquare;  // lines 1-4
  ExpectInvalid(v + "f 1 2 5\n", "bad.obj:5:");
  ExpectInvalid(v + "\n\nf 1 2 9\n", "bad.obj:7: vertex index 9 is out of range");
  ExpectInvalid(v + "f 0 1 2\n", "bad.obj:5: vertex index 0");
  ExpectInvalid(v + "f -5 1 2\n", "bad.obj:5: relative vertex index -5");
  ExpectInvalid(v + "f 1 2\n", "bad.obj:5: face needs at least 3 corners");
  ExpectInvalid(v + "f\n", "bad.obj:5: face needs at least 3 corners");
  ExpectInvalid(v + "f 1 a 3\n", "bad.obj:5: face corner 'a'");
  ExpectInvalid(v + "f 1 2x 3\n", "bad.obj:5: malformed face corner '2x'");
  ExpectInvalid(v + "f 1 2/x 3\n", "bad.obj:5: malformed face corner '2/x'");
  ExpectInvalid(v + "f 1 2 99999999999\n", "bad.obj:5: vertex index 99999999999");
  ExpectInvalid("v 1 2\n", "bad.obj:1: vertex needs three coordinates");
  ExpectInvalid("v 1 2 z\n", "bad.obj:1: bad vertex coordinate 'z'");
}

TEST(LoadMeshTest, MissingFileIsNotFound) {
  StatusOr<Mesh> mesh = io::LoadMesh(kData + "/no_such_mesh.obj");
  ASSERT_FALSE(mesh.ok());
  EXPECT_EQ(mesh.status().code(), StatusCode::kNotFound);
  EXPECT_NE(mesh.status().message().find("no_such_mesh.obj"), std::string::npos);
  EXPECT_EQ(io::LoadMesh(kData + "/no_such_mesh.drc").status().code(), StatusCode::kNotFound);
}

TEST(LoadMeshTest, UnknownExtensionOrDirectoryIsInvalid) {
  EXPECT_EQ(io::LoadMesh(kData + "/README.md").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(io::LoadMesh(kData + "/teapot").status().code(), StatusCode::kInvalidArgument);
  const std::filesystem::path dir =
      ::testing::TempDir() + std::to_string(getpid()) + "_directory.obj";
  std::filesystem::create_directory(dir);
  EXPECT_EQ(io::LoadMesh(dir.string()).status().code(), StatusCode::kInvalidArgument);
  std::filesystem::remove(dir);
}

TEST(LoadMeshTest, ExtensionIsCaseInsensitive) {
  TempFile obj("upper.OBJ", std::string(kSquare) + "f 1 2 3 4\n");
  StatusOr<Mesh> mesh = io::LoadMesh(obj.path());
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  EXPECT_EQ(mesh->triangles.size(), 2u);
  TempFile drc("upper.DrC", ReadAll(kData + "/teapot.drc"));
  EXPECT_TRUE(io::LoadMesh(drc.path()).ok());
}

TEST(LoadMeshTest, ObjErrorsNameThePath) {
  TempFile obj("bad_index.obj", std::string(kSquare) + "f 1 2 7\n");
  StatusOr<Mesh> mesh = io::LoadMesh(obj.path());
  ASSERT_FALSE(mesh.ok());
  EXPECT_EQ(mesh.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(mesh.status().message().find(obj.path() + ":5:"), std::string::npos)
      << mesh.status().message();
}

TEST(LoadMeshTest, SharedMeshesHaveTheirPublishedCounts) {
  struct Expected {
    const char* file;
    size_t vertices, faces;
  };
  for (const Expected& e : {Expected{"bunny.obj", 1839, 3674}, Expected{"teapot.obj", 792, 992},
                            Expected{"spider.obj", 762, 1368}, Expected{"test_nm.obj", 114, 170},
                            Expected{"car.obj", 1856, 1744}, Expected{"bunny.drc", 1839, 3674},
                            Expected{"teapot.drc", 530, 992}}) {
    SCOPED_TRACE(e.file);
    StatusOr<Mesh> mesh = io::LoadMesh(kData + "/" + e.file);
    ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
    EXPECT_EQ(mesh->positions.size(), e.vertices);
    EXPECT_EQ(mesh->triangles.size(), e.faces);
    for (const glm::uvec3& t : mesh->triangles)
      for (int c = 0; c < 3; ++c) ASSERT_LT(t[c], mesh->positions.size());
  }
}

float NearestDistance(const glm::vec3& p, const std::vector<glm::vec3>& points) {
  float best = std::numeric_limits<float>::infinity();
  for (const glm::vec3& q : points) best = std::min(best, glm::distance(p, q));
  return best;
}

TEST(LoadMeshTest, TeapotDracoMatchesTheObjWithinQuantization) {
  StatusOr<Mesh> obj = io::LoadMesh(kData + "/teapot.obj");
  StatusOr<Mesh> drc = io::LoadMesh(kData + "/teapot.drc");
  ASSERT_TRUE(obj.ok() && drc.ok());
  ASSERT_EQ(obj->triangles.size(), 992u);
  ASSERT_EQ(drc->triangles.size(), 992u);

  const Box3 box = TriangleBounds(*obj);
  const glm::dvec3 size = box.Size();
  // 11-bit quantization over the largest extent: error at most half a step per axis.
  const double step = std::max({size.x, size.y, size.z}) / ((1 << 11) - 1);
  const float tolerance = float(std::sqrt(3.0) * 0.5 * step * 1.01);
  for (const glm::vec3& p : drc->positions)
    ASSERT_LE(NearestDistance(p, obj->positions), tolerance);
  for (const glm::vec3& p : obj->positions)
    ASSERT_LE(NearestDistance(p, drc->positions), tolerance);

  // Faces are reordered by the encoder; each decoded triangle's corners must still be close
  // to the corners of some OBJ triangle with the same centroid.
  std::vector<glm::vec3> centroids;
  for (const glm::uvec3& t : obj->triangles)
    centroids.push_back((obj->positions[t.x] + obj->positions[t.y] + obj->positions[t.z]) / 3.0f);
  for (const glm::uvec3& t : drc->triangles) {
    const glm::vec3 c = (drc->positions[t.x] + drc->positions[t.y] + drc->positions[t.z]) / 3.0f;
    ASSERT_LE(NearestDistance(c, centroids), tolerance);
  }
}

std::string Encode(draco::Encoder& encoder, const draco::Mesh* mesh,
                   const draco::PointCloud* cloud) {
  draco::EncoderBuffer buffer;
  const draco::Status status = mesh ? encoder.EncodeMeshToBuffer(*mesh, &buffer)
                                    : encoder.EncodePointCloudToBuffer(*cloud, &buffer);
  EXPECT_TRUE(status.ok()) << status.error_msg_string();
  return std::string(buffer.data(), buffer.size());
}

TEST(DracoTest, PointCloudIsRejected) {
  const std::string bytes = testing::EncodePointCloud();
  ASSERT_FALSE(bytes.empty());

  TempFile file("cloud.drc", bytes);
  StatusOr<Mesh> mesh = io::LoadMesh(file.path());
  ASSERT_FALSE(mesh.ok());
  EXPECT_EQ(mesh.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(mesh.status().message().find("point cloud"), std::string::npos)
      << mesh.status().message();
}

TEST(DracoTest, MeshWithoutPositionsIsRejected) {
  draco::TriangleSoupMeshBuilder builder;
  builder.Start(1);
  const int att = builder.AddAttribute(draco::GeometryAttribute::GENERIC, 3, draco::DT_FLOAT32);
  const float a[3] = {0, 0, 0}, b[3] = {1, 0, 0}, c[3] = {0, 1, 0};
  builder.SetAttributeValuesForFace(att, draco::FaceIndex(0), a, b, c);
  std::unique_ptr<draco::Mesh> source = builder.Finalize();
  ASSERT_NE(source, nullptr);
  draco::Encoder encoder;
  encoder.SetEncodingMethod(draco::MESH_SEQUENTIAL_ENCODING);
  const std::string bytes = Encode(encoder, source.get(), nullptr);
  ASSERT_FALSE(bytes.empty());

  StatusOr<Mesh> mesh =
      io::DecodeDracoMesh(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  ASSERT_FALSE(mesh.ok());
  EXPECT_EQ(mesh.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(mesh.status().message().find("POSITION"), std::string::npos) << mesh.status().message();
}

TEST(DracoTest, GarbageIsInvalidArgument) {
  std::string garbage(4096, '\0');
  uint32_t state = 12345;
  for (char& c : garbage) {
    state = state * 1664525u + 1013904223u;
    c = char(state >> 24);
  }
  for (const std::string& bytes : {garbage, std::string("DRACO") + garbage, std::string("x")}) {
    StatusOr<Mesh> mesh =
        io::DecodeDracoMesh(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    ASSERT_FALSE(mesh.ok());
    EXPECT_EQ(mesh.status().code(), StatusCode::kInvalidArgument);
  }
  EXPECT_EQ(io::DecodeDracoMesh(nullptr, 0).status().code(), StatusCode::kInvalidArgument);
  TempFile file("garbage.drc", garbage);
  EXPECT_EQ(io::LoadMesh(file.path()).status().code(), StatusCode::kInvalidArgument);
}

TEST(DracoTest, EveryTruncatedPrefixFailsCleanly) {
  const std::string bytes = ReadAll(kData + "/teapot.drc");
  ASSERT_EQ(bytes.size(), 1872u);
  for (size_t n = 0; n < bytes.size(); ++n) {
    // A copy of exactly n bytes, so that reading past the end is caught by sanitizers.
    std::vector<uint8_t> prefix(bytes.begin(), bytes.begin() + n);
    StatusOr<Mesh> mesh = io::DecodeDracoMesh(prefix.data(), prefix.size());
    // Draco may stop before the end of its stream; all that matters is a clean outcome.
    if (mesh.ok()) {
      for (const glm::uvec3& t : mesh->triangles)
        for (int c = 0; c < 3; ++c) ASSERT_LT(t[c], mesh->positions.size());
    } else {
      EXPECT_EQ(mesh.status().code(), StatusCode::kInvalidArgument) << n;
    }
  }
}

TEST(DracoTest, CorruptedBytesFailCleanly) {
  const std::string bytes = ReadAll(kData + "/teapot.drc");
  uint32_t state = 99;
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<uint8_t> copy(bytes.begin(), bytes.end());
    for (int k = 0; k < 4; ++k) {
      state = state * 1664525u + 1013904223u;
      copy[state % copy.size()] ^= uint8_t(1u << ((state >> 8) & 7));
    }
    StatusOr<Mesh> mesh = io::DecodeDracoMesh(copy.data(), copy.size());
    if (mesh.ok()) {
      for (const glm::uvec3& t : mesh->triangles)
        for (int c = 0; c < 3; ++c) ASSERT_LT(t[c], mesh->positions.size());
    }
  }
}

}  // namespace
}  // namespace voxel::client
