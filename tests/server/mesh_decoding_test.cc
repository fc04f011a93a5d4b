#include "server/mesh_decoding.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "tests/server/server_test_util.h"

namespace voxel::server {
namespace {

using testing::EncodeDraco;

void ExpectRejected(const std::string& bytes, StatusCode code, const std::string& words,
                    const MeshLimits& limits = {}) {
  StatusOr<Mesh> mesh = DecodeUploadedMesh(bytes, limits);
  ASSERT_FALSE(mesh.ok()) << words;
  EXPECT_EQ(mesh.status().code(), code) << mesh.status().ToString();
  EXPECT_NE(mesh.status().message().find(words), std::string::npos) << mesh.status().message();
}

TEST(MeshDecodingTest, DecodesAValidMesh) {
  const Mesh box = MakeBox({0, 0, 0}, {1, 2, 3});
  StatusOr<Mesh> mesh = DecodeUploadedMesh(EncodeDraco(box), {});
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  EXPECT_EQ(mesh->triangles.size(), 12u);
}

TEST(MeshDecodingTest, BytesAfterTheMeshAreRefused) {
  const std::string draco = EncodeDraco(MakeBox({0, 0, 0}, {1, 2, 3}));
  ExpectRejected(draco + "x", StatusCode::kInvalidArgument, "1 bytes after the end of the mesh");
  ExpectRejected(draco + draco, StatusCode::kInvalidArgument, "bytes after the end of the mesh");
}

TEST(MeshDecodingTest, BitstreamsBefore2AreRefusedBeforeTheDecode) {
  // The fuzzer's input that had Draco reserve 5.5 GB: a version 1.254 edgebreaker header.
  const unsigned char bomb[] = {
      0x44, 0x52, 0x41, 0x43, 0x4f, 0x01, 0xfe, 0x01, 0x01, 0x00, 0x00, 0x02, 0x90, 0xb0,
      0x89, 0x01, 0xb2, 0xa5, 0x92, 0x02, 0x44, 0x52, 0x44, 0x52, 0x41, 0x43, 0x41, 0x43,
      0x4f, 0x4f, 0x02, 0x02, 0x01, 0x01, 0xff, 0xff, 0x01, 0x00, 0x92, 0xdc, 0x00, 0x01,
      0xfe, 0x00, 0x04, 0xe6, 0xcc, 0x18, 0x01, 0x01, 0x0b, 0x00, 0x00};
  ExpectRejected(std::string(reinterpret_cast<const char*>(bomb), sizeof(bomb)),
                 StatusCode::kInvalidArgument, "Draco bitstream 1.254 is older than 2.0");
  // A current file still decodes; its version is what Debian's encoder writes.
  const std::string current = EncodeDraco(MakeBox({0, 0, 0}, {1, 2, 3}));
  ASSERT_GE(current.size(), 7u);
  EXPECT_EQ(current[5], 2);
  EXPECT_TRUE(DecodeUploadedMesh(current, {}).ok());
}

TEST(MeshDecodingTest, NoBytesNamesMeshChunk) {
  ExpectRejected("", StatusCode::kInvalidArgument, "mesh_chunk:");
}

TEST(MeshDecodingTest, RandomBytesAreInvalidArgument) {
  uint32_t state = 7;
  for (size_t size : {1, 3, 16, 100, 4096}) {
    std::string bytes(size, '\0');
    for (char& c : bytes) {
      state = state * 1664525u + 1013904223u;
      c = char(state >> 24);
    }
    ExpectRejected(bytes, StatusCode::kInvalidArgument, "mesh:");
  }
}

TEST(MeshDecodingTest, EveryTruncatedPrefixIsRejectedWithoutACrash) {
  const std::string full = EncodeDraco(MakeUvSphere({0, 0, 0}, 1.0, 12, 6));
  ASSERT_GT(full.size(), 50u);
  for (size_t n = 1; n < full.size(); ++n) {
    StatusOr<Mesh> mesh = DecodeUploadedMesh(std::string_view(full).substr(0, n), {});
    // Draco may decode a prefix that ends exactly after some stream; what it returns must
    // then still be a valid mesh. Mostly it is an error naming the mesh.
    if (!mesh.ok()) {
      EXPECT_EQ(mesh.status().code(), StatusCode::kInvalidArgument) << n;
      EXPECT_EQ(mesh.status().message().rfind("mesh:", 0), 0u) << mesh.status().message();
    }
  }
}

TEST(MeshDecodingTest, PointCloudIsRejected) {
  ExpectRejected(testing::EncodePointCloud(), StatusCode::kInvalidArgument, "point cloud");
}

// Found by mesh_decoding_fuzzer: bool positions holding a byte other than 0 or 1 were read as
// bool (undefined behaviour, UBSan's report). Bools are refused whatever their bytes; integer
// positions are still numbers.
TEST(MeshDecodingTest, BoolPositionsAreRejectedAndIntegerOnesDecoded) {
  const std::string bools[3] = {std::string("\x02\x00\x01", 3), std::string("\x01\x02\x00", 3),
                                std::string("\x00\x01\x02", 3)};
  const std::string bool_mesh = testing::EncodeTriangleWithPositionType(draco::DT_BOOL, bools);
  ASSERT_FALSE(bool_mesh.empty()) << "Draco refused to encode bool positions";
  ExpectRejected(bool_mesh, StatusCode::kInvalidArgument, "POSITION values are stored as bool");

  const uint8_t xyz[3][3] = {{0, 0, 0}, {4, 0, 0}, {0, 4, 1}};
  std::string uint8s[3];
  for (int v = 0; v < 3; ++v) uint8s[v] = std::string(reinterpret_cast<const char*>(xyz[v]), 3);
  StatusOr<Mesh> mesh =
      DecodeUploadedMesh(testing::EncodeTriangleWithPositionType(draco::DT_UINT8, uint8s), {});
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  ASSERT_EQ(mesh->triangles.size(), 1u);
  ASSERT_EQ(mesh->positions.size(), 3u);
  std::vector<glm::vec3> got(mesh->positions.begin(), mesh->positions.end());
  std::sort(got.begin(), got.end(), [](const glm::vec3& a, const glm::vec3& b) {
    return std::tie(a.x, a.y, a.z) < std::tie(b.x, b.y, b.z);
  });
  EXPECT_EQ(got[0], glm::vec3(0, 0, 0));
  EXPECT_EQ(got[1], glm::vec3(0, 4, 1));
  EXPECT_EQ(got[2], glm::vec3(4, 0, 0));
}

TEST(MeshDecodingTest, MeshWithoutTrianglesIsRejected) {
  Mesh empty;
  const std::string bytes = EncodeDraco(empty, {.sequential = true});
  if (bytes.empty()) GTEST_SKIP() << "Draco refuses to encode a mesh without faces";
  ExpectRejected(bytes, StatusCode::kInvalidArgument, "no triangles");
}

TEST(MeshDecodingTest, NonFinitePositionsAreRejected) {
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    Mesh box = MakeBox({0, 0, 0}, {1, 1, 1});
    box.positions[3].y = bad;
    ExpectRejected(EncodeDraco(box, {.sequential = true}), StatusCode::kInvalidArgument,
                   "not finite");
  }
}

TEST(MeshDecodingTest, TooManyTrianglesIsResourceExhausted) {
  ExpectRejected(EncodeDraco(MakeBox({0, 0, 0}, {1, 1, 1})), StatusCode::kResourceExhausted,
                 "max_triangles", MeshLimits{11});
}

}  // namespace
}  // namespace voxel::server
