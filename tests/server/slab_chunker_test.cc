#include "server/slab_chunker.h"

#include <random>

#include <gtest/gtest.h>

#include "tests/common/random_volume.h"

#include "common/rle.h"

namespace voxel::server {
namespace {

BitVolume RandomVolume(glm::uvec3 dims, double density, uint32_t seed) {
  return testing::RandomVolume(dims, seed, density);
}

// Feeds the slabs of `source` one at a time, reassembles the pieces as a client would and
// checks the wire rules on the way.
BitVolume Reassemble(const BitVolume& source, size_t max_bytes, size_t* pieces) {
  BitVolume out(source.dims());
  SlabChunker chunker(max_bytes);
  std::vector<RunsChunk> chunks;
  for (uint32_t x = 0; x < source.dims().x; ++x)
    if (auto chunk = chunker.Add(x, EncodeRuns(source, x, x + 1))) chunks.push_back(std::move(*chunk));
  if (auto chunk = chunker.Flush()) chunks.push_back(std::move(*chunk));
  EXPECT_FALSE(chunker.Flush().has_value());
  uint32_t next = 0;
  *pieces = 0;
  for (RunsChunk& chunk : chunks) {
    ++*pieces;
    EXPECT_EQ(chunk.x_begin, next);
    EXPECT_LT(chunk.x_begin, chunk.x_end);
    size_t bytes = 0;
    for (uint32_t r : chunk.runs) bytes += VarintBytes(r);
    if (chunk.x_end - chunk.x_begin > 1) {
      EXPECT_LE(bytes, max_bytes);
    }
    EXPECT_EQ(chunk.runs, EncodeRuns(source, chunk.x_begin, chunk.x_end))
        << "[" << chunk.x_begin << ", " << chunk.x_end << ")";
    Status s = DecodeRuns(chunk.runs.data(), chunk.runs.size(), chunk.x_begin, chunk.x_end, &out);
    EXPECT_TRUE(s.ok()) << s.ToString();
    next = chunk.x_end;
  }
  EXPECT_EQ(next, source.dims().x);
  return out;
}

TEST(SlabChunkerTest, PiecesCoverWholeSlabsAndDecodeToTheVolume) {
  for (double density : {0.0, 0.02, 0.5, 0.98, 1.0}) {
    const BitVolume v = RandomVolume({23, 70, 9}, density, 3);
    for (size_t max_bytes : {size_t(1), size_t(64), size_t(700), size_t(1) << 20}) {
      size_t pieces = 0;
      EXPECT_TRUE(Reassemble(v, max_bytes, &pieces) == v) << density << " " << max_bytes;
      if (max_bytes == 1) {
        EXPECT_EQ(pieces, 23u);  // never less than one slab per piece
      }
      if (max_bytes == (size_t(1) << 20)) {
        EXPECT_LE(pieces, 4u);  // 4 KiB, 8 KiB, ... for the ~14 KB of runs
      }
    }
  }
}

// The first piece leaves after 4 KiB of runs, however large pieces may be: the client gets the
// first slabs soon; later pieces double up to the limit.
TEST(SlabChunkerTest, FirstPiecesAreSmallThenGrowToTheLimit) {
  const BitVolume v = RandomVolume({400, 64, 16}, 0.5, 11);  // ~510 bytes of runs a slab
  SlabChunker chunker(size_t(64) << 10);
  std::vector<size_t> sizes;
  for (uint32_t x = 0; x < v.dims().x; ++x) {
    if (auto chunk = chunker.Add(x, EncodeRuns(v, x, x + 1))) {
      size_t bytes = 0;
      for (uint32_t r : chunk->runs) bytes += VarintBytes(r);
      sizes.push_back(bytes);
    }
  }
  ASSERT_GE(sizes.size(), 6u);
  EXPECT_LE(sizes[0], 4096u);
  EXPECT_GT(sizes[0], 3000u);
  for (size_t i = 1; i < 5; ++i) EXPECT_GT(sizes[i], sizes[i - 1]) << i;
  EXPECT_LE(sizes[5], size_t(64) << 10);
  EXPECT_GT(sizes[5], size_t(60) << 10);
}

TEST(SlabChunkerTest, JoinsRunsAcrossSlabSeams) {
  std::vector<uint32_t> into = {0, 5};   // ends solid
  AppendSlabRuns({0, 3, 2}, &into);      // starts solid
  EXPECT_EQ(into, (std::vector<uint32_t>{0, 8, 2}));
  into = {4};                            // ends empty
  AppendSlabRuns({1, 2}, &into);
  EXPECT_EQ(into, (std::vector<uint32_t>{5, 2}));
  into = {4, 1};
  AppendSlabRuns({4294967295u, 0, 3}, &into);  // a split long run stays split correctly
  EXPECT_EQ(into, (std::vector<uint32_t>{4, 1, 4294967295u, 0, 3}));
}

}  // namespace
}  // namespace voxel::server
