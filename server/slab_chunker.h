// Packs a reply's x slabs, handed over one at a time in x order, into VoxelRuns-sized pieces:
// each piece covers whole x slabs, decodes on its own, and holds at most `max_bytes` of packed
// varint runs unless a single slab needs more (a slab is the smallest piece the wire allows).
// The first pieces are smaller (4 KiB, doubling up to `max_bytes`), so that the first slabs
// leave as soon as they exist rather than after a whole piece of them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

namespace voxel::server {

struct RunsChunk {
  uint32_t x_begin = 0;
  uint32_t x_end = 0;
  std::vector<uint32_t> runs;  // as EncodeRuns(volume, x_begin, x_end) would give
};

// Default piece size: well under gRPC's 4 MiB default receive limit on the client side.
constexpr size_t kDefaultChunkBytes = size_t(1) << 20;

class SlabChunker {
 public:
  explicit SlabChunker(size_t max_bytes = kDefaultChunkBytes);

  // Adds the runs of slab x (EncodeRuns of that slab alone; x one more than the last slab
  // added, or any x first); returns the piece this completes, if any.
  std::optional<RunsChunk> Add(uint32_t x, std::vector<uint32_t> slab_runs);
  // The piece still open, if any.
  std::optional<RunsChunk> Flush();

 private:
  size_t max_bytes_;
  size_t piece_bytes_;  // the open piece's limit: grows to max_bytes_
  std::optional<RunsChunk> open_;
  size_t open_bytes_ = 0;
};

// Bytes of `value` as a protobuf varint.
inline size_t VarintBytes(uint32_t value) {
  size_t n = 1;
  while (value >= 0x80) {
    value >>= 7;
    ++n;
  }
  return n;
}

// Appends the runs of the slab after `into`'s (both start with an empty run), joining the run
// that spans the seam so that the result reads as one encoding of both ranges.
void AppendSlabRuns(const std::vector<uint32_t>& slab, std::vector<uint32_t>* into);

}  // namespace voxel::server
