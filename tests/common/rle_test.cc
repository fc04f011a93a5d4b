#include "common/rle.h"

#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "tests/common/random_volume.h"
#include <zlib.h>

#include "common/rle_internal.h"

namespace voxel {
namespace {

constexpr uint32_t kMax = std::numeric_limits<uint32_t>::max();

BitVolume Random(glm::uvec3 dims, uint32_t seed, double density) {
  return testing::RandomVolume(dims, seed, density);
}

// Long runs crossing words and rows: a random walk that flips rarely.
BitVolume Blocky(glm::uvec3 dims, uint32_t seed) {
  BitVolume v(dims);
  std::mt19937 rng(seed);
  std::bernoulli_distribution flip(0.004);
  bool on = flip(rng);
  for (uint32_t x = 0; x < dims.x; ++x)
    for (uint32_t z = 0; z < dims.z; ++z)
      for (uint32_t y = 0; y < dims.y; ++y) {
        if (flip(rng)) on = !on;
        if (on) v.Set(x, y, z);
      }
  return v;
}

// The obvious encoder, one voxel at a time, as the reference.
std::vector<uint32_t> NaiveRuns(const BitVolume& v, uint32_t x_begin, uint32_t x_end) {
  std::vector<uint32_t> runs;
  bool current = false;
  uint32_t length = 0;
  for (uint32_t x = x_begin; x < x_end; ++x)
    for (uint32_t z = 0; z < v.dims().z; ++z)
      for (uint32_t y = 0; y < v.dims().y; ++y) {
        if (v.Get(x, y, z) != current) {
          runs.push_back(length);
          current = !current;
          length = 0;
        }
        ++length;
      }
  runs.push_back(length);
  return runs;
}

uint64_t Voxels(const glm::uvec3& d, uint32_t x_begin, uint32_t x_end) {
  return uint64_t(x_end - x_begin) * d.z * d.y;
}

const glm::uvec3 kDims[] = {{1, 1, 1}, {3, 5, 7}, {64, 64, 64}, {17, 129, 33}, {4, 63, 9},
                            {3, 65, 2}, {2, 128, 3}};

TEST(RleTest, RoundTripsRandomVolumesOfOddDims) {
  uint32_t seed = 1;
  for (const glm::uvec3& d : kDims) {
    for (double density : {0.05, 0.5, 0.95}) {
      SCOPED_TRACE(::testing::Message() << d.x << "x" << d.y << "x" << d.z << " p=" << density);
      const BitVolume v = Random(d, seed++, density);
      const std::vector<uint32_t> runs = EncodeRuns(v, 0, d.x);
      EXPECT_EQ(runs, NaiveRuns(v, 0, d.x));
      BitVolume out = Random(d, seed++, 0.5);  // stale content must be overwritten
      ASSERT_TRUE(DecodeRuns(runs.data(), runs.size(), 0, d.x, &out).ok());
      EXPECT_EQ(out, v);
    }
  }
}

TEST(RleTest, RoundTripsLongRunsAcrossWordsAndRows) {
  uint32_t seed = 100;
  for (const glm::uvec3& d : kDims) {
    SCOPED_TRACE(::testing::Message() << d.x << "x" << d.y << "x" << d.z);
    const BitVolume v = Blocky(d, seed++);
    const std::vector<uint32_t> runs = EncodeRuns(v, 0, d.x);
    EXPECT_EQ(runs, NaiveRuns(v, 0, d.x));
    BitVolume out(d);
    ASSERT_TRUE(DecodeRuns(runs.data(), runs.size(), 0, d.x, &out).ok());
    EXPECT_EQ(out, v);
  }
}

TEST(RleTest, SlabRangesInChunksReassembleTheVolume) {
  uint32_t seed = 200;
  for (const glm::uvec3& d : kDims) {
    const BitVolume v = Random(d, seed++, 0.3);
    for (uint32_t chunk : {1u, 2u, 5u, d.x}) {
      SCOPED_TRACE(::testing::Message() << d.x << "x" << d.y << "x" << d.z << " chunk " << chunk);
      BitVolume out = Random(d, seed++, 0.5);
      for (uint32_t x = 0; x < d.x; x += chunk) {
        const uint32_t x_end = std::min(d.x, x + chunk);
        const std::vector<uint32_t> runs = EncodeRuns(v, x, x_end);
        EXPECT_EQ(runs, NaiveRuns(v, x, x_end));
        ASSERT_TRUE(DecodeRuns(runs.data(), runs.size(), x, x_end, &out).ok());
      }
      EXPECT_EQ(out, v);
    }
  }
}

TEST(RleTest, DecodingOneRangeLeavesOtherSlabsUntouched) {
  const glm::uvec3 d(6, 70, 3);
  const BitVolume v = Random(d, 7, 0.5);
  const BitVolume before = Random(d, 8, 0.5);
  BitVolume out = before;
  const std::vector<uint32_t> runs = EncodeRuns(v, 2, 4);
  ASSERT_TRUE(DecodeRuns(runs.data(), runs.size(), 2, 4, &out).ok());
  for (uint32_t x = 0; x < d.x; ++x)
    for (uint32_t z = 0; z < d.z; ++z)
      for (uint32_t y = 0; y < d.y; ++y)
        ASSERT_EQ(out.Get(x, y, z), (x >= 2 && x < 4 ? v : before).Get(x, y, z));
}

TEST(RleTest, RangeStartingSolidHasZeroFirstRun) {
  BitVolume v({2, 3, 2});
  v.Set(0, 0, 0);
  v.Set(0, 1, 0);
  v.Set(1, 2, 1);
  EXPECT_EQ(EncodeRuns(v, 0, 2), (std::vector<uint32_t>{0, 2, 9, 1}));
  EXPECT_EQ(EncodeRuns(v, 1, 2), (std::vector<uint32_t>{5, 1}));
  BitVolume out({2, 3, 2});
  const std::vector<uint32_t> runs = EncodeRuns(v, 0, 2);
  ASSERT_TRUE(DecodeRuns(runs.data(), runs.size(), 0, 2, &out).ok());
  EXPECT_EQ(out, v);
}

TEST(RleTest, EmptyAndSolidVolumesAreOneRun) {
  for (const glm::uvec3& d : kDims) {
    SCOPED_TRACE(::testing::Message() << d.x << "x" << d.y << "x" << d.z);
    const uint32_t total = uint32_t(Voxels(d, 0, d.x));
    BitVolume empty(d);
    EXPECT_EQ(EncodeRuns(empty, 0, d.x), std::vector<uint32_t>{total});
    BitVolume solid = Random(d, 1, 1.0);
    ASSERT_EQ(solid.Count(), total);
    const std::vector<uint32_t> runs = EncodeRuns(solid, 0, d.x);
    EXPECT_EQ(runs, (std::vector<uint32_t>{0, total}));
    BitVolume out(d);
    ASSERT_TRUE(DecodeRuns(runs.data(), runs.size(), 0, d.x, &out).ok());
    EXPECT_EQ(out, solid);
    const std::vector<uint32_t> none{total};
    ASSERT_TRUE(DecodeRuns(none.data(), none.size(), 0, d.x, &out).ok());
    EXPECT_EQ(out, empty);
  }
}

TEST(RleTest, LongRunsSplitAsMaxZeroRest) {
  const auto split = [](uint64_t length) {
    std::vector<uint32_t> runs(internal::RunEntries(length) + 1, 12345);
    uint32_t* end = internal::WriteRun(length, runs.data());
    EXPECT_EQ(end, runs.data() + runs.size() - 1);
    EXPECT_EQ(runs.back(), 12345u);  // nothing written past RunEntries
    runs.pop_back();
    return runs;
  };
  EXPECT_EQ(split(0), std::vector<uint32_t>{0});
  EXPECT_EQ(split(7), std::vector<uint32_t>{7});
  EXPECT_EQ(split(kMax), std::vector<uint32_t>{kMax});
  EXPECT_EQ(split(uint64_t(kMax) + 1), (std::vector<uint32_t>{kMax, 0, 1}));
  EXPECT_EQ(split(2 * uint64_t(kMax)), (std::vector<uint32_t>{kMax, 0, kMax}));
  EXPECT_EQ(split(2 * uint64_t(kMax) + 5), (std::vector<uint32_t>{kMax, 0, kMax, 0, 5}));
  EXPECT_EQ(internal::RunEntries(uint64_t(1) << 40), 1 + 2 * 256u);
}

TEST(RleTest, ZeroRunPairsAnywhereDecodeToNothing) {
  // max, 0, rest relies on this: an empty run of the other value keeps the alternation.
  const glm::uvec3 d(3, 5, 7);
  const BitVolume v = Random(d, 3, 0.5);
  const std::vector<uint32_t> runs = EncodeRuns(v, 0, d.x);
  for (size_t at = 0; at <= runs.size(); ++at) {
    std::vector<uint32_t> padded = runs;
    padded.insert(padded.begin() + at, {0, 0});
    BitVolume out(d);
    ASSERT_TRUE(DecodeRuns(padded.data(), padded.size(), 0, d.x, &out).ok()) << at;
    EXPECT_EQ(out, v) << at;
  }
}

TEST(RleTest, EveryTruncationIsInvalidAndLeavesTheVolumeUntouched) {
  const glm::uvec3 d(5, 17, 4);
  const BitVolume v = Random(d, 4, 0.4);
  const std::vector<uint32_t> runs = EncodeRuns(v, 0, d.x);
  ASSERT_GT(runs.size(), 10u);
  const BitVolume before = Random(d, 5, 0.5);
  for (size_t n = 0; n < runs.size(); ++n) {
    BitVolume out = before;
    const Status s = DecodeRuns(runs.data(), n, 0, d.x, &out);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << n;
    EXPECT_EQ(out, before) << n;
  }
}

TEST(RleTest, ExtraRunsAreInvalid) {
  const glm::uvec3 d(3, 5, 7);
  const BitVolume v = Random(d, 6, 0.5);
  const std::vector<uint32_t> runs = EncodeRuns(v, 0, d.x);
  BitVolume out(d);
  for (std::vector<uint32_t> extra : {std::vector<uint32_t>{1}, std::vector<uint32_t>{0, 1},
                                      std::vector<uint32_t>{kMax}}) {
    std::vector<uint32_t> longer = runs;
    longer.insert(longer.end(), extra.begin(), extra.end());
    EXPECT_EQ(DecodeRuns(longer.data(), longer.size(), 0, d.x, &out).code(),
              StatusCode::kInvalidArgument);
  }
  // A run list for the right voxel count but one slab too many.
  const std::vector<uint32_t> two_slabs = EncodeRuns(v, 0, 2);
  EXPECT_EQ(DecodeRuns(two_slabs.data(), two_slabs.size(), 0, 1, &out).code(),
            StatusCode::kInvalidArgument);
}

TEST(RleTest, SumsThatOverflowAreInvalid) {
  const glm::uvec3 d(3, 5, 7);  // 105 voxels
  BitVolume out(d);
  const auto decode = [&](const std::vector<uint32_t>& runs) {
    return DecodeRuns(runs.data(), runs.size(), 0, d.x, &out).code();
  };
  // 32-bit sums of these wrap to exactly 105.
  EXPECT_EQ(decode({kMax, 106}), StatusCode::kInvalidArgument);
  EXPECT_EQ(decode({100, kMax, 6}), StatusCode::kInvalidArgument);
  EXPECT_EQ(decode({kMax, kMax, 107}), StatusCode::kInvalidArgument);
  // A 64-bit sum only wraps after 2^32 maximal runs (16 GiB of list); the decoder compares each
  // run with what is left rather than summing, so a long list of them fails at its first run.
  EXPECT_EQ(decode(std::vector<uint32_t>(1 << 16, kMax)), StatusCode::kInvalidArgument);
  EXPECT_EQ(decode({0, 105, kMax, 1}), StatusCode::kInvalidArgument);
  EXPECT_EQ(out.Count(), 0u);
}

TEST(RleTest, BadSlabRangesAndEmptyListsAreInvalid) {
  const glm::uvec3 d(3, 5, 7);
  BitVolume out(d);
  const std::vector<uint32_t> one_slab{35};
  const auto decode = [&](uint32_t x_begin, uint32_t x_end) {
    return DecodeRuns(one_slab.data(), one_slab.size(), x_begin, x_end, &out).code();
  };
  EXPECT_EQ(decode(0, 1), StatusCode::kOk);
  EXPECT_EQ(decode(2, 3), StatusCode::kOk);
  EXPECT_EQ(decode(1, 1), StatusCode::kInvalidArgument);  // x_begin == x_end
  EXPECT_EQ(decode(2, 1), StatusCode::kInvalidArgument);  // x_begin > x_end
  EXPECT_EQ(decode(3, 4), StatusCode::kInvalidArgument);  // x_end > nx
  EXPECT_EQ(decode(kMax, 0), StatusCode::kInvalidArgument);
  EXPECT_EQ(decode(kMax - 1, kMax), StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodeRuns(one_slab.data(), 0, 0, 1, &out).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodeRuns(nullptr, 0, 0, 1, &out).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodeRuns(one_slab.data(), 1, 0, 1, nullptr).code(), StatusCode::kInvalidArgument);
  BitVolume no_voxels;
  EXPECT_EQ(DecodeRuns(one_slab.data(), 1, 0, 1, &no_voxels).code(),
            StatusCode::kInvalidArgument);
}

TEST(RleTest, RandomRunListsNeverCrashAndDecodeAsTheyRead) {
  // Hostile lists of small runs: whatever decodes must match a voxel-at-a-time reading.
  const glm::uvec3 d(3, 67, 2);
  const uint64_t total = Voxels(d, 0, d.x);
  std::mt19937 rng(9);
  int accepted = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<uint32_t> runs;
    uint64_t sum = 0;
    std::uniform_int_distribution<uint32_t> len(0, trial % 2 ? 3 : 90);
    while (sum < total - 10) {
      runs.push_back(len(rng));
      sum += runs.back();
    }
    runs.push_back(uint32_t(total - sum) + (trial % 4 == 0 ? 0 : int(rng() % 3) - 1));
    BitVolume out = Random(d, trial, 0.5);
    const Status s = DecodeRuns(runs.data(), runs.size(), 0, d.x, &out);
    uint64_t covered = 0;
    for (uint32_t r : runs) covered += r;
    if (covered != total) {
      EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
      continue;
    }
    ASSERT_TRUE(s.ok()) << s.ToString();
    ++accepted;
    uint64_t pos = 0;
    bool solid = false;
    for (uint32_t r : runs) {
      for (uint32_t i = 0; i < r; ++i, ++pos) {
        const uint32_t y = uint32_t(pos % d.y), z = uint32_t(pos / d.y % d.z),
                       x = uint32_t(pos / d.y / d.z);
        ASSERT_EQ(out.Get(x, y, z), solid) << pos;
      }
      solid = !solid;
    }
  }
  EXPECT_GT(accepted, 400);
}

uint32_t ZlibCrcOfPackBits(const BitVolume& v) {
  const std::vector<uint8_t> packed = v.PackBits();
  return uint32_t(crc32_z(crc32_z(0, nullptr, 0), packed.data(), packed.size()));
}

// Decodes [x_begin, x_end) slab by slab into a volume, checking the slabs come in order.
Status DecodeBySlabInto(const std::vector<uint32_t>& runs, uint32_t x_begin, uint32_t x_end,
                        BitVolume* volume, uint32_t* slabs_seen) {
  const glm::uvec3 d = volume->dims();
  *slabs_seen = 0;
  return DecodeRunsBySlab(runs.data(), runs.size(), x_begin, x_end, d,
                          [&](uint32_t x, const BitVolume& slab) {
                            EXPECT_EQ(x, x_begin + *slabs_seen);
                            EXPECT_EQ(slab.dims(), glm::uvec3(1, d.y, d.z));
                            volume->OrAt(slab, glm::uvec3(x, 0, 0));
                            ++*slabs_seen;
                            return Status::Ok();
                          });
}

TEST(RleTest, SlabBySlabDecodingEqualsTheWholeDecoder) {
  uint32_t seed = 0;
  for (const glm::uvec3& d : kDims) {
    for (const BitVolume& v : {Random(d, ++seed, 0.5), Blocky(d, ++seed), Random(d, ++seed, 0.0),
                               Random(d, ++seed, 1.0)}) {
      for (uint32_t x_begin : {0u, d.x / 2}) {
        const uint32_t x_end = d.x;
        std::vector<uint32_t> runs = EncodeRuns(v, x_begin, x_end);
        runs.insert(runs.begin() + runs.size() / 2, {0, 0});  // zero pairs anywhere are allowed
        BitVolume whole(d), sliced(d);
        ASSERT_TRUE(DecodeRuns(runs.data(), runs.size(), x_begin, x_end, &whole).ok());
        uint32_t seen = 0;
        ASSERT_TRUE(DecodeBySlabInto(runs, x_begin, x_end, &sliced, &seen).ok());
        EXPECT_EQ(seen, x_end - x_begin);
        EXPECT_EQ(sliced, whole);
      }
    }
  }
}

TEST(RleTest, SlabBySlabDecodingSplitsLongRunsAtSlabEnds) {
  // Runs far longer than one slab, one starting at a slab's last voxel.
  const glm::uvec3 d(6, 70, 3);
  BitVolume v(d);
  for (uint32_t x = 1; x < 5; ++x)
    for (uint32_t z = 0; z < d.z; ++z)
      for (uint32_t y = 0; y < d.y; ++y) v.Set(x, y, z);
  v.Set(0, 69, 2);  // the solid run starts at the last voxel of slab 0
  const std::vector<uint32_t> runs = EncodeRuns(v, 0, d.x);
  ASSERT_EQ(runs.size(), 3u);
  BitVolume sliced(d);
  uint32_t seen = 0;
  ASSERT_TRUE(DecodeBySlabInto(runs, 0, d.x, &sliced, &seen).ok());
  EXPECT_EQ(seen, d.x);
  EXPECT_EQ(sliced, v);
}

TEST(RleTest, SlabBySlabDecodingRejectsWhatTheWholeDecoderDoesBeforeAnySlab) {
  const glm::uvec3 d(5, 17, 4);
  const BitVolume v = Random(d, 4, 0.4);
  std::vector<uint32_t> runs = EncodeRuns(v, 0, d.x);
  for (size_t n = 0; n < runs.size(); ++n) {  // every truncation
    BitVolume out(d);
    uint32_t seen = 0;
    EXPECT_EQ(DecodeBySlabInto(std::vector<uint32_t>(runs.begin(), runs.begin() + n), 0, d.x,
                               &out, &seen).code(),
              StatusCode::kInvalidArgument) << n;
    EXPECT_EQ(seen, 0u) << n;
  }
  runs.push_back(1);  // one voxel too many
  BitVolume out(d);
  uint32_t seen = 0;
  EXPECT_EQ(DecodeBySlabInto(runs, 0, d.x, &out, &seen).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(seen, 0u);
  EXPECT_EQ(DecodeBySlabInto(runs, 3, 2, &out, &seen).code(), StatusCode::kInvalidArgument);
}

TEST(RleTest, SlabBySlabDecodingStopsAtTheCallersError) {
  const glm::uvec3 d(4, 8, 8);
  const std::vector<uint32_t> runs = EncodeRuns(Random(d, 9, 0.5), 0, d.x);
  int calls = 0;
  const Status s = DecodeRunsBySlab(runs.data(), runs.size(), 0, d.x, d,
                                    [&](uint32_t x, const BitVolume&) {
                                      ++calls;
                                      return x == 1 ? Internal("disk full") : Status::Ok();
                                    });
  EXPECT_EQ(s.code(), StatusCode::kInternal);
  EXPECT_EQ(calls, 2);
}

TEST(VolumeChecksumTest, SlabsInAnyPiecesGiveTheWholeVolumesCrcAndCount) {
  uint32_t seed = 100;
  for (const glm::uvec3& d : kDims) {
    const BitVolume v = Random(d, ++seed, 0.3);
    for (uint32_t piece : {1u, 2u, 5u}) {
      VolumeChecksum checksum;
      for (uint32_t x = 0; x < d.x; x += piece) {
        const uint32_t k = std::min(piece, d.x - x);
        BitVolume part({k, d.y, d.z});
        std::copy(v.Row(x, 0), v.Row(x, 0) + size_t(k) * d.z * v.row_words(), part.data());
        checksum.Add(part);
      }
      EXPECT_EQ(checksum.solid_voxels(), v.Count());
      // Against zlib itself: rows of whole words (ny = 64, 128) go to the crc as they lie.
      EXPECT_EQ(checksum.Finish(), ZlibCrcOfPackBits(v)) << d.x << "x" << d.y << "x" << d.z << " " << piece;
    }
  }
}

TEST(VolumeCrc32Test, EqualsZlibCrcOfPackBits) {
  const glm::uvec3 dims[] = {{1, 1, 1},  {3, 5, 7},    {8, 8, 8},   {2, 64, 3},  {5, 128, 2},
                             {4, 63, 9}, {3, 65, 3},   {7, 1, 13},  {2, 200, 5}, {17, 129, 33},
                             {64, 100, 64} /* > one internal buffer */, {16, 192, 16}};
  uint32_t seed = 11;
  for (const glm::uvec3& d : dims) {
    for (double density : {0.0, 0.5, 1.0}) {
      SCOPED_TRACE(::testing::Message() << d.x << "x" << d.y << "x" << d.z << " p=" << density);
      const BitVolume v = Random(d, seed++, density);
      EXPECT_EQ(VolumeCrc32(v), ZlibCrcOfPackBits(v));
    }
  }
}

TEST(VolumeCrc32Test, EmptyVolumeIsCrcOfNothing) {
  EXPECT_EQ(VolumeCrc32(BitVolume()), 0u);
  EXPECT_EQ(VolumeCrc32(BitVolume({0, 5, 5})), 0u);
}

TEST(VolumeCrc32Test, SeesEveryVoxel) {
  const glm::uvec3 d(3, 37, 5);
  const BitVolume v = Random(d, 12, 0.5);
  const uint32_t crc = VolumeCrc32(v);
  for (uint32_t x = 0; x < d.x; ++x)
    for (uint32_t z = 0; z < d.z; ++z)
      for (uint32_t y = 0; y < d.y; ++y) {
        BitVolume flipped = v;
        flipped.Set(x, y, z, !v.Get(x, y, z));
        ASSERT_NE(VolumeCrc32(flipped), crc) << x << " " << y << " " << z;
      }
}

}  // namespace
}  // namespace voxel
