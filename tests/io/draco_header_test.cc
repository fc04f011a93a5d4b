// The counts PeekDracoMeshCounts reads without decoding, against what Draco's own decoder
// builds from the same bytes: both encodings, metadata, every bitstream version of the shared
// originals, and malformed input.
#include "io/draco_header.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "draco/compression/decode.h"
#include "draco/compression/encode.h"
#include "draco/metadata/geometry_metadata.h"
#include "io/draco_decoding.h"
#include "io/draco_encoding.h"
#include "tests/common/draco_test_util.h"
#include "tests/support/shapes.h"

namespace voxel::io {
namespace {

std::unique_ptr<draco::Mesh> DracoDecode(const std::string& bytes) {
  draco::DecoderBuffer buffer;
  buffer.Init(bytes.data(), bytes.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  return decoded.ok() ? std::move(decoded).value() : nullptr;
}

void ExpectCountsOfDracosDecode(const std::string& name, const std::string& bytes) {
  SCOPED_TRACE(name);
  const std::unique_ptr<draco::Mesh> mesh = DracoDecode(bytes);
  ASSERT_TRUE(mesh) << "Draco cannot decode the case itself";
  const std::optional<DracoMeshCounts> counts = PeekDracoMeshCounts(bytes);
  ASSERT_TRUE(counts.has_value());
  EXPECT_EQ(counts->faces, mesh->num_faces());
  EXPECT_GT(counts->vertices, 0u);
  EXPECT_LE(counts->vertices, uint64_t(mesh->num_points()));
}

TEST(DracoHeaderTest, CountsMatchDracosDecodeForBothEncodings) {
  const Mesh sphere = MakeUvSphere({0, 0, 0}, 1.0, 40, 20);
  for (bool sequential : {false, true})
    for (int bits : {0, 11})
      for (int speed : {0, 5, 10}) {
        DracoEncodeOptions options;
        options.sequential = sequential;
        options.quantization_bits = bits;
        options.speed = speed;
        StatusOr<std::string> bytes = EncodeDracoMesh(sphere, options);
        ASSERT_TRUE(bytes.ok());
        ExpectCountsOfDracosDecode(std::string(sequential ? "sequential" : "edgebreaker") +
                                       " bits " + std::to_string(bits) + " speed " + std::to_string(speed),
                                   *bytes);
      }
}

TEST(DracoHeaderTest, MetadataBeforeTheConnectivityIsSkipped) {
  StatusOr<std::string> plain = EncodeDracoMesh(MakeBox({0, 0, 0}, {1, 2, 3}));
  ASSERT_TRUE(plain.ok());
  std::unique_ptr<draco::Mesh> mesh = DracoDecode(*plain);
  ASSERT_TRUE(mesh);
  auto metadata = std::make_unique<draco::GeometryMetadata>();
  metadata->AddEntryString("name", std::string(300, 'n'));  // a value longer than 255 bytes
  metadata->AddEntryInt("level", 3);
  auto child = std::make_unique<draco::Metadata>();
  child->AddEntryDouble("scale", 0.5);
  auto grandchild = std::make_unique<draco::Metadata>();
  grandchild->AddEntryString("k", "v");
  child->AddSubMetadata("deeper", std::move(grandchild));
  metadata->AddSubMetadata("child", std::move(child));
  auto attribute = std::make_unique<draco::AttributeMetadata>();
  attribute->AddEntryString("semantic", "position");
  metadata->AddAttributeMetadata(std::move(attribute));
  mesh->AddMetadata(std::move(metadata));
  for (int sequential : {0, 1}) {
    draco::Encoder encoder;
    encoder.SetEncodingMethod(sequential ? draco::MESH_SEQUENTIAL_ENCODING : draco::MESH_EDGEBREAKER_ENCODING);
    draco::EncoderBuffer buffer;
    ASSERT_TRUE(encoder.EncodeMeshToBuffer(*mesh, &buffer).ok());
    const std::string bytes(buffer.data(), buffer.size());
    ASSERT_NE(uint8_t(bytes[10]) & 0x80, 0) << "the metadata flag must be set";
    ExpectCountsOfDracosDecode(sequential ? "sequential + metadata" : "edgebreaker + metadata", bytes);
  }
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

// Every .drc the project carries and, beside the checkout (CI has it), the shared set with its
// originals from several Draco versions: 2.x files are read, older ones are left to the decoder.
TEST(DracoHeaderTest, EveryKnownFileIsReadOrLeftToTheDecoder) {
  std::vector<std::filesystem::path> folders = {VOXEL_TEST_DATA};
  const std::filesystem::path shared =
      std::filesystem::path(VOXEL_TEST_DATA).parent_path().parent_path().parent_path() / "shared" /
      "data" / "meshes";
  if (std::filesystem::is_directory(shared)) {
    folders.push_back(shared);
    folders.push_back(shared / "draco-originals");
  }
  int read = 0;
  for (const std::filesystem::path& folder : folders)
    for (const auto& entry : std::filesystem::directory_iterator(folder)) {
      if (entry.path().extension() != ".drc") continue;
      const std::string bytes = ReadFile(entry.path());
      const uint8_t major = bytes.size() > 5 ? uint8_t(bytes[5]) : 0;
      if (major == 2) {
        ExpectCountsOfDracosDecode(entry.path().string(), bytes);
        ++read;
      } else {
        EXPECT_FALSE(PeekDracoMeshCounts(bytes).has_value()) << entry.path();
      }
    }
  EXPECT_GE(read, 2) << "tests/data alone has two 2.x files";
}

TEST(DracoHeaderTest, MalformedBytesAreLeftToTheDecoder) {
  StatusOr<std::string> bytes = EncodeDracoMesh(MakeUvSphere({0, 0, 0}, 1.0, 12, 6));
  ASSERT_TRUE(bytes.ok());
  // Every prefix that ends inside the counts, and a few that do not start like Draco.
  for (size_t n = 0; n < 13; ++n)
    EXPECT_FALSE(PeekDracoMeshCounts(bytes->substr(0, n)).has_value()) << n;
  std::string not_draco = *bytes;
  not_draco[0] = 'X';
  EXPECT_FALSE(PeekDracoMeshCounts(not_draco).has_value());
  std::string point_cloud = testing::EncodePointCloud();
  ASSERT_FALSE(point_cloud.empty());
  EXPECT_FALSE(PeekDracoMeshCounts(point_cloud).has_value());
  std::string endless_varint = bytes->substr(0, 12) + std::string(16, '\xff');
  EXPECT_FALSE(PeekDracoMeshCounts(endless_varint).has_value());
}

}  // namespace
}  // namespace voxel::io
