// .vdb read back with OpenVDB's own reader, .npy with a parser written here from NumPy's format
// description (numpy itself reads both .npy and .npz in tests/io/numpy_vdb_readback_test.py).
#include <gtest/gtest.h>
#include <openvdb/openvdb.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "io/npy_writer.h"
#include "io/vdb_writer.h"
#include "tests/common/random_volume.h"

namespace voxel::io {
namespace {

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + std::to_string(getpid()) + "_" + name;
}

struct ScopedPath {
  explicit ScopedPath(const std::string& name) : path(TempPath(name)) {}
  ~ScopedPath() { std::remove(path.c_str()); }
  std::string path;
};

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

// A grid that is neither cubic nor at the origin, with axes that are not multiples of 8.
Grid OffsetGrid(glm::uvec3 dims) {
  Grid grid;
  grid.dims = dims;
  grid.origin = glm::dvec3(-3.25, 10.5, 0.125);
  grid.voxel_size = 0.375;
  return grid;
}

// Random voxels, plus a solid box that covers whole 8^3 blocks and cuts others, so
// that the writer's tiles and OpenVDB's pruning are exercised beside partial leaves.
BitVolume MixedVolume(glm::uvec3 dims, uint32_t seed) {
  BitVolume volume = testing::RandomVolume(dims, seed, 0.3);
  for (uint32_t x = 8; x < std::min(dims.x, 40u); ++x)
    for (uint32_t z = 0; z < std::min(dims.z, 33u); ++z)
      for (uint32_t y = 16; y < std::min(dims.y, 61u); ++y) volume.Set(x, y, z);
  return volume;
}

openvdb::FloatGrid::Ptr ReadOnlyGrid(const std::string& path, std::string* name) {
  openvdb::initialize();
  openvdb::io::File file(path);
  file.open();
  openvdb::GridPtrVecPtr grids = file.getGrids();
  file.close();
  EXPECT_EQ(grids->size(), 1u);
  if (grids->empty()) return nullptr;
  *name = (*grids)[0]->getName();
  return openvdb::gridPtrCast<openvdb::FloatGrid>((*grids)[0]);
}

TEST(VdbWriterTest, ActiveVoxelsAreTheSolidOnesAndCentersLandInWorldSpace) {
  for (const glm::uvec3 dims : {glm::uvec3(45, 70, 37), glm::uvec3(1, 1, 1), glm::uvec3(130, 9, 64)}) {
    SCOPED_TRACE(std::to_string(dims.x) + "x" + std::to_string(dims.y) + "x" + std::to_string(dims.z));
    const Grid grid = OffsetGrid(dims);
    const BitVolume volume = MixedVolume(dims, dims.x * 7 + dims.y);
    ScopedPath file("mixed.vdb");
    const VolumeMetadata metadata = {"meshes/part.obj", "solid", "grouped", "leak-aware", 3};
    ASSERT_TRUE(WriteVdb(file.path, volume, grid, metadata).ok());

    std::string name;
    const openvdb::FloatGrid::Ptr vdb = ReadOnlyGrid(file.path, &name);
    ASSERT_TRUE(vdb);
    EXPECT_EQ(name, "solid");
    EXPECT_EQ(vdb->getGridClass(), openvdb::GRID_FOG_VOLUME);
    EXPECT_EQ(vdb->activeVoxelCount(), volume.Count());
    const openvdb::FloatGrid::ConstAccessor voxels = vdb->getConstAccessor();
    uint64_t mismatches = 0;
    for (uint32_t x = 0; x < dims.x; ++x)
      for (uint32_t y = 0; y < dims.y; ++y)
        for (uint32_t z = 0; z < dims.z; ++z) {
          const openvdb::Coord ijk{int(x), int(y), int(z)};
          const bool solid = volume.Get(x, y, z);
          mismatches += voxels.isValueOn(ijk) != solid || voxels.getValue(ijk) != (solid ? 1.0f : 0.0f);
        }
    EXPECT_EQ(mismatches, 0u);
    for (const glm::uvec3 ijk : {glm::uvec3(0), dims - 1u, glm::uvec3(dims.x / 2, 0, dims.z - 1)}) {
      const openvdb::Vec3d world = vdb->indexToWorld(openvdb::Vec3d(ijk.x, ijk.y, ijk.z));
      const glm::dvec3 center = grid.Center(ijk.x, ijk.y, ijk.z);
      EXPECT_NEAR(world.x(), center.x, 1e-12);
      EXPECT_NEAR(world.y(), center.y, 1e-12);
      EXPECT_NEAR(world.z(), center.z, 1e-12);
    }
    EXPECT_EQ(vdb->metaValue<std::string>("voxelize_source"), "meshes/part.obj");
    EXPECT_EQ(vdb->metaValue<std::string>("voxelize_method"), "grouped");
    EXPECT_EQ(vdb->metaValue<int64_t>("voxelize_groups"), 3);
    EXPECT_EQ(vdb->metaValue<openvdb::Vec3i>("voxelize_dims"), openvdb::Vec3i(int(dims.x), int(dims.y), int(dims.z)));
  }
}

TEST(VdbWriterTest, ASolidBlockIsStoredAsTilesNotLeaves) {
  const glm::uvec3 dims(256, 128, 128);
  BitVolume volume(dims);
  for (uint32_t x = 0; x < 128; ++x)
    for (uint32_t z = 0; z < 128; ++z)
      for (uint32_t y = 0; y < 128; ++y) volume.Set(x, y, z);
  ScopedPath file("block.vdb");
  ASSERT_TRUE(WriteVdb(file.path, volume, OffsetGrid(dims), {"", "surface", "grouped", "plain", 1}).ok());
  std::string name;
  const openvdb::FloatGrid::Ptr vdb = ReadOnlyGrid(file.path, &name);
  ASSERT_TRUE(vdb);
  EXPECT_EQ(name, "surface");
  EXPECT_EQ(vdb->activeVoxelCount(), volume.Count());
  // One 128^3 node's worth of solid: pruned into a tile, no leaf left.
  EXPECT_EQ(vdb->tree().leafCount(), 0u);
  // Dense floats would be 8 MiB; a tile costs the nodes' masks only.
  EXPECT_LT(ReadAll(file.path).size(), 65536u) << "a solid block must not be written densely";
}

// The file NumPy's format 1.0 gives for `volume` as uint8 of shape (nx, ny, nz), C order: the
// bytes WriteNpy has always written, built here from the format's description.
std::string ExpectedNpy(const BitVolume& volume) {
  const glm::uvec3 d = volume.dims();
  std::string dict = "{'descr': '|u1', 'fortran_order': False, 'shape': (" + std::to_string(d.x) +
                     ", " + std::to_string(d.y) + ", " + std::to_string(d.z) + "), }";
  while ((10 + dict.size() + 1) % 64 != 0) dict += ' ';  // the data starts 64-byte aligned
  dict += '\n';
  std::string file = std::string("\x93NUMPY\x01\x00", 8);
  file += char(dict.size() & 0xff);
  file += char(dict.size() >> 8);
  file += dict;
  for (uint32_t x = 0; x < d.x; ++x)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t z = 0; z < d.z; ++z) file += char(volume.Get(x, y, z) ? 1 : 0);
  return file;
}

TEST(NpyWriterTest, HeaderAndBytesFollowNumPysFormat) {
  const glm::uvec3 dims(5, 70, 9);
  const BitVolume volume = testing::RandomVolume(dims, 11, 0.4);
  ScopedPath file("v.npy");
  ASSERT_TRUE(WriteNpy(file.path, volume, OffsetGrid(dims)).ok());
  const std::string bytes = ReadAll(file.path);
  ASSERT_GE(bytes.size(), 10u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x93NUMPY\x01\x00", 8));
  const size_t header_length = uint8_t(bytes[8]) | size_t(uint8_t(bytes[9])) << 8;
  const size_t data_at = 10 + header_length;
  EXPECT_EQ(data_at % 64, 0u) << "data starts aligned";
  const std::string dict = bytes.substr(10, header_length);
  EXPECT_NE(dict.find("'descr': '|u1'"), std::string::npos) << dict;
  EXPECT_NE(dict.find("'fortran_order': False"), std::string::npos) << dict;
  EXPECT_NE(dict.find("'shape': (5, 70, 9)"), std::string::npos) << dict;
  EXPECT_EQ(dict.back(), '\n');
  ASSERT_EQ(bytes.size(), data_at + size_t(dims.x) * dims.y * dims.z);
  uint64_t mismatches = 0;
  for (uint32_t x = 0; x < dims.x; ++x)
    for (uint32_t y = 0; y < dims.y; ++y)
      for (uint32_t z = 0; z < dims.z; ++z) {
        const uint8_t value = uint8_t(bytes[data_at + (size_t(x) * dims.y + y) * dims.z + z]);
        mismatches += value != (volume.Get(x, y, z) ? 1 : 0);
      }
  EXPECT_EQ(mismatches, 0u);
  EXPECT_TRUE(bytes == ExpectedNpy(volume));
}

// Streamed slab by slab, the file is byte for byte the one above, across word boundaries of y.
TEST(NpyWriterTest, StreamedSlabsWriteTheSameBytes) {
  for (const glm::uvec3 dims : {glm::uvec3(5, 70, 9), glm::uvec3(45, 70, 37), glm::uvec3(1, 1, 1),
                                glm::uvec3(3, 64, 2)}) {
    SCOPED_TRACE(std::to_string(dims.x) + "x" + std::to_string(dims.y) + "x" + std::to_string(dims.z));
    const BitVolume volume = testing::RandomVolume(dims, 12, 0.4);
    ScopedPath file("streamed.npy");
    StatusOr<NpyStreamWriter> writer = NpyStreamWriter::Create(file.path, OffsetGrid(dims));
    ASSERT_TRUE(writer.ok()) << writer.status().ToString();
    for (uint32_t x = 0; x < dims.x; ++x) {
      BitVolume slab(glm::uvec3(1, dims.y, dims.z));
      for (uint32_t z = 0; z < dims.z; ++z)
        for (uint32_t y = 0; y < dims.y; ++y)
          if (volume.Get(x, y, z)) slab.Set(0, y, z);
      ASSERT_TRUE(writer->AddSlab(slab).ok());
    }
    EXPECT_TRUE(ReadAll(file.path).empty()) << "nothing under the final name before Finish";
    ASSERT_TRUE(writer->Finish().ok());
    EXPECT_TRUE(ReadAll(file.path) == ExpectedNpy(volume));
  }
}

TEST(NpyWriterTest, SmallFloatArraysHaveTheirShapes) {
  const std::string vector = NpyFloat64Array({1.5, -2.0, 3.0}, {3});
  EXPECT_NE(vector.find("'descr': '<f8'"), std::string::npos);
  EXPECT_NE(vector.find("'shape': (3,)"), std::string::npos);
  EXPECT_EQ((vector.size() - 3 * sizeof(double)) % 64, 0u) << "data starts aligned";
  const std::string scalar = NpyFloat64Array({0.25}, {});
  EXPECT_NE(scalar.find("'shape': ()"), std::string::npos);
  double value = 0;
  std::memcpy(&value, scalar.data() + scalar.size() - sizeof(double), sizeof(double));
  EXPECT_EQ(value, 0.25);
}

}  // namespace
}  // namespace voxel::io
