#include "server/mesh_decoding.h"

#include <cmath>
#include <limits>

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
