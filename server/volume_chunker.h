// Cuts a finished volume into VoxelRuns-sized pieces for the stream: each piece covers whole
// x-slabs, decodes on its own, and holds at most `max_bytes` of packed varint runs unless a
// single slab needs more (a slab is the smallest piece the wire allows).
//
// Pieces are made one at a time as the stream asks for them, so a call holds the volume plus
// one encoded piece, never the whole encoding: a slow client costs its own volume and one
// message, and stalls nobody else.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/bit_volume.h"

namespace voxel::server {

struct RunsChunk {
  uint32_t x_begin = 0;
  uint32_t x_end = 0;
  std::vector<uint32_t> runs;  // as EncodeRuns(volume, x_begin, x_end) would give
};

// Default piece size: well under gRPC's 4 MiB default receive limit on the client side.
constexpr size_t kDefaultChunkBytes = size_t(1) << 20;

class VolumeChunker {
 public:
  // `volume` must outlive the chunker and not change while it is used.
  explicit VolumeChunker(const BitVolume* volume, size_t max_bytes = kDefaultChunkBytes);

  bool done() const { return next_x_ >= volume_->dims().x && pending_.empty(); }
  // The next piece, in increasing x. Precondition: !done().
  RunsChunk Next();

 private:
  const BitVolume* volume_;
  size_t max_bytes_;
  uint32_t next_x_ = 0;             // first slab not yet encoded
  std::vector<uint32_t> pending_;   // runs of slab next_x_ - 1, encoded but not yet placed
  size_t pending_bytes_ = 0;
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
