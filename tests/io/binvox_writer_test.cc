#include "io/binvox_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace voxel::client {
namespace {

std::string TempPath(const std::string& name) {
  return testing::TempDir() + std::to_string(getpid()) + "_" + name;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void WriteAll(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

Grid CubeGrid(uint32_t d, glm::dvec3 origin, double voxel_size) {
  Grid grid;
  grid.dims = glm::uvec3(d);
  grid.origin = origin;
  grid.voxel_size = voxel_size;
  return grid;
}

TEST(BinvoxTest, HeaderIsExact) {
  const Grid grid = CubeGrid(2, {-1.25, 0.1, 3.0}, 0.5);
  BitVolume volume(grid.dims);
  volume.Set(0, 0, 0);
  const std::string path = TempPath("header.binvox");
  ASSERT_TRUE(io::WriteBinvox(path, volume, grid).ok());
  const std::string bytes = ReadAll(path);
  const std::string header =
      "#binvox 1\ndim 2 2 2\ntranslate -1.25 0.10000000000000001 3\nscale 1\ndata\n";
  ASSERT_GE(bytes.size(), header.size());
  EXPECT_EQ(bytes.substr(0, header.size()), header);
  // Voxel (0,0,0) first in binvox order, then the other seven empty.
  EXPECT_EQ(bytes.substr(header.size()), std::string("\x01\x01\x00\x07", 4));
  std::remove(path.c_str());
}

TEST(BinvoxTest, RoundTripKeepsVolumeAndGrid) {
  const Grid grid = CubeGrid(37, {-0.123456789012345, 1e-3, 12345.678901234567}, 0.0271828182845);
  BitVolume volume(grid.dims);
  uint32_t state = 7;
  for (uint32_t x = 0; x < 37; ++x)
    for (uint32_t y = 0; y < 37; ++y)
      for (uint32_t z = 0; z < 37; ++z) {
        state = state * 1664525u + 1013904223u;
        // Mix long runs (a ball) with noise so both run kinds occur.
        const int dx = int(x) - 18, dy = int(y) - 18, dz = int(z) - 18;
        const bool ball = dx * dx + dy * dy + dz * dz < 150;
        if (ball != ((state >> 28) == 0)) volume.Set(x, y, z);
      }
  const std::string path = TempPath("round_trip.binvox");
  ASSERT_TRUE(io::WriteBinvox(path, volume, grid).ok());
  auto read = io::ReadBinvox(path);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  const auto& [volume2, grid2] = read.value();
  EXPECT_TRUE(volume2 == volume);
  EXPECT_EQ(volume2.Count(), volume.Count());
  EXPECT_EQ(grid2.dims, grid.dims);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(grid2.origin[a], grid.origin[a], 1e-12);
  EXPECT_NEAR(grid2.voxel_size * 37, grid.voxel_size * 37, 1e-12);
  EXPECT_NEAR(grid2.voxel_size, grid.voxel_size, 1e-12);
  std::remove(path.c_str());
}

TEST(BinvoxTest, RoundTripOfFullAndEmptyVolumesAcrossWordBoundaries) {
  for (uint32_t d : {1u, 63u, 64u, 65u, 130u}) {
    SCOPED_TRACE(d);
    const Grid grid = CubeGrid(d, {0, 0, 0}, 1.0);
    for (bool full : {false, true}) {
      BitVolume volume(grid.dims);
      if (full)
        for (uint32_t x = 0; x < d; ++x)
          for (uint32_t z = 0; z < d; ++z)
            for (uint32_t y = 0; y < d; ++y) volume.Set(x, y, z);
      const std::string path = TempPath("full.binvox");
      ASSERT_TRUE(io::WriteBinvox(path, volume, grid).ok());
      auto read = io::ReadBinvox(path);
      ASSERT_TRUE(read.ok()) << read.status().ToString();
      EXPECT_TRUE(read->first == volume);
      std::remove(path.c_str());
    }
  }
}

// An independent reader, from the format's description only: header lines, then (value, count)
// byte pairs over the voxels with x slowest, then z, then y fastest.
TEST(BinvoxTest, IndependentReaderSeesEveryVoxel) {
  const uint32_t d = 23;
  const Grid grid = CubeGrid(d, {1.5, -2.0, 0.25}, 0.125);
  BitVolume volume(grid.dims);
  uint32_t state = 11;
  for (uint32_t x = 0; x < d; ++x)
    for (uint32_t y = 0; y < d; ++y)
      for (uint32_t z = 0; z < d; ++z) {
        state = state * 1664525u + 1013904223u;
        if ((state >> 28) < 5 || (x + 2 * y + z) % 7 == 0) volume.Set(x, y, z);
      }
  const std::string path = TempPath("independent.binvox");
  ASSERT_TRUE(io::WriteBinvox(path, volume, grid).ok());
  const std::string bytes = ReadAll(path);
  std::istringstream header(bytes.substr(0, bytes.find("data\n")));
  std::string magic, word;
  std::getline(header, magic);
  EXPECT_EQ(magic, "#binvox 1");
  uint32_t dims[3] = {0, 0, 0};
  double translate[3] = {0, 0, 0}, scale = 0;
  while (header >> word) {
    if (word == "dim") header >> dims[0] >> dims[1] >> dims[2];
    if (word == "translate") header >> translate[0] >> translate[1] >> translate[2];
    if (word == "scale") header >> scale;
  }
  EXPECT_EQ(dims[0], d);
  EXPECT_EQ(dims[2], d);
  EXPECT_DOUBLE_EQ(translate[1], -2.0);
  EXPECT_DOUBLE_EQ(scale, d * 0.125);
  std::vector<bool> voxels;
  for (size_t i = bytes.find("data\n") + 5; i + 1 < bytes.size(); i += 2)
    voxels.insert(voxels.end(), uint8_t(bytes[i + 1]), bytes[i] != 0);
  ASSERT_EQ(voxels.size(), size_t(d) * d * d);
  size_t differing = 0;
  for (uint32_t x = 0; x < d; ++x)
    for (uint32_t z = 0; z < d; ++z)
      for (uint32_t y = 0; y < d; ++y)
        differing += voxels[(size_t(x) * d + z) * d + y] != volume.Get(x, y, z);
  EXPECT_EQ(differing, 0u);
  EXPECT_GT(volume.Count(), 1000u);
  std::remove(path.c_str());
}

TEST(BinvoxTest, LongRunsAreSplitAt255) {
  const Grid grid = CubeGrid(10, {0, 0, 0}, 0.1);  // 1000 voxels
  BitVolume volume(grid.dims);
  // The first 600 voxels in binvox order (x slowest, z, y fastest) are set: x in 0..5.
  for (uint32_t x = 0; x < 6; ++x)
    for (uint32_t z = 0; z < 10; ++z)
      for (uint32_t y = 0; y < 10; ++y) volume.Set(x, y, z);
  const std::string path = TempPath("runs.binvox");
  ASSERT_TRUE(io::WriteBinvox(path, volume, grid).ok());
  const std::string bytes = ReadAll(path);
  const size_t data = bytes.find("data\n") + 5;
  const std::string expected("\x01\xff\x01\xff\x01\x5a\x00\xff\x00\x91",
                             10);  // 255+255+90, 255+145
  EXPECT_EQ(bytes.substr(data), expected);
  std::remove(path.c_str());
}

// A slab at a time gives the same bytes as the whole volume, across word and run boundaries.
TEST(BinvoxTest, StreamedSlabsWriteTheSameBytesAsTheVolume) {
  for (const uint32_t d : {1u, 5u, 64u, 70u}) {
    const Grid grid = CubeGrid(d, {0.5, -2.0, 1.0}, 0.25);
    BitVolume volume(grid.dims);
    uint32_t seed = d;
    for (uint32_t x = 0; x < d; ++x)
      for (uint32_t z = 0; z < d; ++z)
        for (uint32_t y = 0; y < d; ++y) {
          seed = seed * 1103515245u + 12345u;
          // Long runs broken now and then, so that runs span rows and slabs.
          if ((seed >> 16) % 97 < 3 || (x + y / 16 + z) % 7 < 3) volume.Set(x, y, z);
        }
    const std::string whole = TempPath("whole.binvox"), streamed = TempPath("streamed.binvox");
    ASSERT_TRUE(io::WriteBinvox(whole, volume, grid).ok());
    StatusOr<io::BinvoxStreamWriter> writer = io::BinvoxStreamWriter::Create(streamed, grid);
    ASSERT_TRUE(writer.ok()) << writer.status().ToString();
    EXPECT_FALSE(ReadAll(streamed).size()) << "nothing under the final name before Finish";
    for (uint32_t x = 0; x < d; ++x) {
      BitVolume slab(glm::uvec3(1, d, d));
      std::copy(volume.Row(x, 0), volume.Row(x, 0) + size_t(d) * volume.row_words(), slab.data());
      ASSERT_TRUE(writer->AddSlab(slab).ok());
    }
    ASSERT_TRUE(writer->Finish().ok());
    EXPECT_EQ(ReadAll(streamed), ReadAll(whole)) << "d = " << d;
    std::remove(whole.c_str());
    std::remove(streamed.c_str());
  }
}

TEST(BinvoxTest, StreamedSlabsOfTheWrongShapeOrCountAreRefused) {
  const Grid grid = CubeGrid(4, {0, 0, 0}, 1.0);
  const std::string path = TempPath("refused.binvox");
  StatusOr<io::BinvoxStreamWriter> writer = io::BinvoxStreamWriter::Create(path, grid);
  ASSERT_TRUE(writer.ok());
  EXPECT_EQ(writer->AddSlab(BitVolume(glm::uvec3(1, 4, 3))).code(), StatusCode::kInvalidArgument);
  for (int x = 0; x < 3; ++x) ASSERT_TRUE(writer->AddSlab(BitVolume(glm::uvec3(1, 4, 4))).ok());
  EXPECT_EQ(writer->Finish().code(), StatusCode::kInvalidArgument) << "a slab is missing";
  EXPECT_FALSE(std::ifstream(path).good()) << "an unfinished file is not left behind";
  Grid flat = grid;
  flat.dims = glm::uvec3(4, 4, 2);
  EXPECT_EQ(io::BinvoxStreamWriter::Create(path, flat).status().code(), StatusCode::kInvalidArgument);
}

TEST(BinvoxTest, NonCubicGridIsRefused) {
  Grid grid = CubeGrid(4, {0, 0, 0}, 1.0);
  grid.dims = {4, 4, 5};
  const std::string path = TempPath("non_cubic.binvox");
  const Status status = io::WriteBinvox(path, BitVolume(grid.dims), grid);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("cubic"), std::string::npos) << status.message();
  EXPECT_FALSE(std::ifstream(path).good());
}

TEST(BinvoxTest, MismatchedVolumeAndBadPathAreRefused) {
  const Grid grid = CubeGrid(4, {0, 0, 0}, 1.0);
  EXPECT_EQ(io::WriteBinvox(TempPath("m.binvox"), BitVolume(glm::uvec3(3)), grid).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(io::WriteBinvox("/nonexistent_dir_for_test/x.binvox", BitVolume(grid.dims), grid).code(),
            StatusCode::kNotFound);
}

TEST(BinvoxTest, HeaderLinesInAnyOrder) {
  const std::string path = TempPath("order.binvox");
  WriteAll(path, std::string("#binvox 1\nscale 2\ntranslate 1 2 3\ndim 2 2 2\ndata\n") +
                     std::string("\x00\x03\x01\x05", 4));
  auto read = io::ReadBinvox(path);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ(read->first.Count(), 5u);
  EXPECT_FALSE(read->first.Get(0, 0, 0));
  EXPECT_TRUE(read->first.Get(0, 1, 1));  // position 3 = x 0, z 1, y 1
  EXPECT_EQ(read->second.origin, glm::dvec3(1, 2, 3));
  EXPECT_EQ(read->second.voxel_size, 1.0);
  std::remove(path.c_str());
}

TEST(BinvoxTest, HostileInputIsInvalidArgument) {
  const std::string ok_header = "#binvox 1\ndim 2 2 2\ntranslate 0 0 0\nscale 1\ndata\n";
  const std::string cases[] = {
      "",
      "#binvox 2\ndim 2 2 2\ntranslate 0 0 0\nscale 1\ndata\n\x01\x08",
      "#binvox 1\ndim 2 2 2\ntranslate 0 0 0\nscale 1\n",                // no data line
      "#binvox 1\ndim 2 2 3\ntranslate 0 0 0\nscale 1\ndata\n\x01\x0c",  // not a cube
      "#binvox 1\ndim 0 0 0\ntranslate 0 0 0\nscale 1\ndata\n",
      "#binvox 1\ndim -2 -2 -2\ntranslate 0 0 0\nscale 1\ndata\n",
      "#binvox 1\ndim 2000000 2000000 2000000\ntranslate 0 0 0\nscale 1\ndata\n\x01\xff",
      "#binvox 1\ndim 1000000 1000000 1000000\ntranslate 0 0 0\nscale 1\ndata\n\x01\xff",
      "#binvox 1\ndim 2 2 2\ntranslate 0 0\nscale 1\ndata\n\x01\x08",
      "#binvox 1\ndim 2 2 2\ntranslate 0 0 nan\nscale 1\ndata\n\x01\x08",
      "#binvox 1\ndim 2 2 2\ntranslate 0 0 0\nscale -1\ndata\n\x01\x08",
      "#binvox 1\ndim 2 2 2\ndim 2 2 2\ntranslate 0 0 0\nscale 1\ndata\n\x01\x08",
      "#binvox 1\ndim 2 2 2\nscale 1\ndata\n\x01\x08",  // no translate
      "#binvox 1\nbogus\ndim 2 2 2\ntranslate 0 0 0\nscale 1\ndata\n\x01\x08",
      ok_header + "\x01\x07",                                               // too few voxels
      ok_header + "\x01\x09",                                               // too many
      ok_header + std::string("\x01\x08\x00", 3),                           // odd byte count
      ok_header + std::string("\x01\x00\x01\x08", 4),                       // zero-length run
      ok_header + "\x02\x08",                                               // value not 0/1
      ok_header + std::string("\x01\x08\x00\x01", 4),                       // trailing run
      std::string("#binvox 1\n") + std::string(100, '\n') + "dim 2 2 2\n",  // endless header
  };
  const std::string path = TempPath("hostile.binvox");
  for (const std::string& bytes : cases) {
    SCOPED_TRACE(bytes.substr(0, 60));
    WriteAll(path, bytes);
    auto read = io::ReadBinvox(path);
    ASSERT_FALSE(read.ok());
    EXPECT_EQ(read.status().code(), StatusCode::kInvalidArgument);
  }
  // Every prefix of a valid file is rejected too, never accepted or crashing.
  WriteAll(path, ok_header + "\x01\x08");
  const std::string valid = ReadAll(path);
  ASSERT_TRUE(io::ReadBinvox(path).ok());
  for (size_t n = 0; n < valid.size(); ++n) {
    WriteAll(path, valid.substr(0, n));
    EXPECT_FALSE(io::ReadBinvox(path).ok()) << n;
  }
  std::remove(path.c_str());
  EXPECT_EQ(io::ReadBinvox(TempPath("missing.binvox")).status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace voxel::client
