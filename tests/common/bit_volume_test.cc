#include "common/bit_volume.h"

#include <cstdint>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "tests/common/random_volume.h"

namespace voxel {
namespace {

// Binvox order index: x slowest, then z, then y fastest.
uint64_t Index(const glm::uvec3& d, uint32_t x, uint32_t y, uint32_t z) {
  return (uint64_t(x) * d.z + z) * d.y + y;
}

BitVolume Random(glm::uvec3 dims, uint32_t seed, double density) {
  return testing::RandomVolume(dims, seed, density);
}

TEST(BitVolumeTest, StartsEmptyAndSetGetRoundTrips) {
  BitVolume v({3, 70, 2});
  EXPECT_EQ(v.Count(), 0u);
  EXPECT_EQ(v.row_words(), 2u);
  EXPECT_EQ(v.row_count(), 6u);
  v.Set(2, 69, 1);
  v.Set(0, 0, 0);
  v.Set(1, 63, 1);
  v.Set(1, 64, 1);
  EXPECT_TRUE(v.Get(2, 69, 1));
  EXPECT_TRUE(v.Get(0, 0, 0));
  EXPECT_TRUE(v.Get(1, 63, 1));
  EXPECT_TRUE(v.Get(1, 64, 1));
  EXPECT_FALSE(v.Get(1, 65, 1));
  EXPECT_FALSE(v.Get(2, 69, 0));
  EXPECT_EQ(v.Count(), 4u);
  v.Set(1, 63, 1, false);
  EXPECT_FALSE(v.Get(1, 63, 1));
  EXPECT_EQ(v.Count(), 3u);
  v.Clear();
  EXPECT_EQ(v.Count(), 0u);
}

TEST(BitVolumeTest, LastWordMaskCoversOnlyValidBits) {
  EXPECT_EQ(BitVolume({1, 70, 1}).LastWordMask(), (uint64_t(1) << 6) - 1);
  EXPECT_EQ(BitVolume({1, 64, 1}).LastWordMask(), ~uint64_t(0));
  EXPECT_EQ(BitVolume({1, 1, 1}).LastWordMask(), uint64_t(1));
}

TEST(BitVolumeTest, PackBitsPutsFirstVoxelInLsbWithXSlowestZThenYFastest) {
  const glm::uvec3 d(2, 3, 5);  // 30 voxels -> 4 bytes
  BitVolume v(d);
  v.Set(0, 0, 0);  // index 0 -> byte 0 bit 0
  v.Set(0, 1, 0);  // index 1 -> byte 0 bit 1 (y is fastest)
  v.Set(0, 0, 1);  // index 3 -> byte 0 bit 3 (then z)
  v.Set(1, 0, 0);  // index 15 -> byte 1 bit 7 (x slowest)
  v.Set(1, 2, 4);  // index 29 -> byte 3 bit 5
  const std::vector<uint8_t> bytes = v.PackBits();
  ASSERT_EQ(bytes.size(), 4u);
  EXPECT_EQ(bytes[0], 0b00001011);
  EXPECT_EQ(bytes[1], 0b10000000);
  EXPECT_EQ(bytes[2], 0);
  EXPECT_EQ(bytes[3], 0b00100000);
}

TEST(BitVolumeTest, PackBitsMatchesIndexFormulaOnRandomVolume) {
  const glm::uvec3 d(5, 67, 3);
  const BitVolume v = Random(d, 7, 0.4);
  const std::vector<uint8_t> bytes = v.PackBits();
  ASSERT_EQ(bytes.size(), (d.x * d.y * d.z + 7) / 8);
  for (uint32_t x = 0; x < d.x; ++x)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t z = 0; z < d.z; ++z) {
        const uint64_t i = Index(d, x, y, z);
        ASSERT_EQ(bool((bytes[i >> 3] >> (i & 7)) & 1), v.Get(x, y, z)) << x << " " << y << " " << z;
      }
}

struct VoxelRun {
  bool value;
  uint64_t length;
};

std::vector<VoxelRun> Runs(const BitVolume& v) {
  std::vector<VoxelRun> runs;
  v.ForEachRun([&](bool value, uint64_t length) { runs.push_back({value, length}); });
  return runs;
}

TEST(BitVolumeTest, ForEachRunCoversEveryVoxelWithAlternatingMaximalRuns) {
  for (const glm::uvec3 d : {glm::uvec3(4, 130, 3), glm::uvec3(3, 64, 2), glm::uvec3(7, 5, 9)}) {
    for (double density : {0.0, 0.02, 0.5, 0.98, 1.0}) {
      const BitVolume v = Random(d, 11, density);
      const std::vector<VoxelRun> runs = Runs(v);
      // Expand the runs and compare against the voxels in binvox order.
      std::vector<bool> expanded;
      for (size_t i = 0; i < runs.size(); ++i) {
        EXPECT_GT(runs[i].length, 0u);
        if (i > 0) {
          EXPECT_NE(runs[i].value, runs[i - 1].value) << "runs must be maximal";
        }
        expanded.insert(expanded.end(), runs[i].length, runs[i].value);
      }
      ASSERT_EQ(expanded.size(), uint64_t(d.x) * d.y * d.z);
      for (uint32_t x = 0; x < d.x; ++x)
        for (uint32_t z = 0; z < d.z; ++z)
          for (uint32_t y = 0; y < d.y; ++y)
            ASSERT_EQ(expanded[Index(d, x, y, z)], v.Get(x, y, z));
    }
  }
}

TEST(BitVolumeTest, ForEachRunOfFullVolumeIsOneTrueRun) {
  BitVolume v({2, 100, 2});
  for (uint32_t x = 0; x < 2; ++x)
    for (uint32_t z = 0; z < 2; ++z)
      for (uint32_t y = 0; y < 100; ++y) v.Set(x, y, z);
  const std::vector<VoxelRun> runs = Runs(v);
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_TRUE(runs[0].value);
  EXPECT_EQ(runs[0].length, 400u);
  EXPECT_EQ(v.Count(), 400u);
}

TEST(BitVolumeTest, OrWithIsUnionOfVoxels) {
  const glm::uvec3 d(3, 80, 4);
  const BitVolume a = Random(d, 1, 0.3);
  const BitVolume b = Random(d, 2, 0.3);
  BitVolume c = a;
  c.OrWith(b);
  uint64_t expected = 0;
  for (uint32_t x = 0; x < d.x; ++x)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t z = 0; z < d.z; ++z) {
        ASSERT_EQ(c.Get(x, y, z), a.Get(x, y, z) || b.Get(x, y, z));
        expected += c.Get(x, y, z);
      }
  EXPECT_EQ(c.Count(), expected);
}

TEST(BitVolumeTest, OrAtPlacesThePartAtEveryOffsetAndLeavesTheRest) {
  const glm::uvec3 d(7, 200, 6);
  const BitVolume base = Random(d, 7, 0.1);
  for (const glm::uvec3 part_dims : {glm::uvec3(3, 64, 2), glm::uvec3(4, 71, 5), glm::uvec3(7, 200, 6),
                                     glm::uvec3(1, 1, 1), glm::uvec3(2, 129, 3)})
    for (const uint32_t y0 : {0u, 1u, 63u, 64u, 65u, 70u, 127u}) {
      if (y0 + part_dims.y > d.y) continue;
      const glm::uvec3 at(d.x - part_dims.x, y0, d.z - part_dims.z);
      const BitVolume part = Random(part_dims, y0 + part_dims.y, 0.5);
      BitVolume v = base;
      v.OrAt(part, at);
      for (uint32_t x = 0; x < d.x; ++x)
        for (uint32_t y = 0; y < d.y; ++y)
          for (uint32_t z = 0; z < d.z; ++z) {
            const glm::uvec3 q = glm::uvec3(x, y, z) - at;
            const bool inside = x >= at.x && y >= at.y && z >= at.z && q.x < part_dims.x &&
                                q.y < part_dims.y && q.z < part_dims.z;
            ASSERT_EQ(v.Get(x, y, z), base.Get(x, y, z) || (inside && part.Get(q.x, q.y, q.z)))
                << x << "," << y << "," << z << " part " << part_dims.y << " at y " << y0;
          }
      // Padding bits stay zero, which Count and == rely on.
      uint64_t counted = 0;
      for (uint32_t x = 0; x < d.x; ++x)
        for (uint32_t z = 0; z < d.z; ++z)
          for (uint32_t y = 0; y < d.y; ++y) counted += v.Get(x, y, z);
      EXPECT_EQ(v.Count(), counted);
    }
}

TEST(BitVolumeTest, EqualityComparesDimsAndVoxels) {
  const BitVolume a = Random({3, 70, 2}, 5, 0.5);
  BitVolume b = a;
  EXPECT_TRUE(a == b);
  b.Set(2, 69, 1, !b.Get(2, 69, 1));
  EXPECT_TRUE(a != b);
  // Same number of voxels and words, different shape.
  EXPECT_FALSE(BitVolume({2, 10, 3}) == BitVolume({3, 10, 2}));
  EXPECT_TRUE(BitVolume({2, 10, 3}) == BitVolume({2, 10, 3}));
}

}  // namespace
}  // namespace voxel
