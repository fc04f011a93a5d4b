#include "server/volume_chunker.h"

#include <cassert>
#include <limits>

#include "common/rle.h"

namespace voxel::server {
namespace {

size_t PackedBytes(const std::vector<uint32_t>& runs) {
  size_t bytes = 0;
  for (uint32_t r : runs) bytes += VarintBytes(r);
  return bytes;
}

// Adds a run of parity `solid` to a run list kept alternating and starting empty.
void PushRun(bool solid, uint64_t length, std::vector<uint32_t>* runs) {
  constexpr uint64_t kMax = std::numeric_limits<uint32_t>::max();
  if (length == 0) return;
  if (runs->empty() && solid) runs->push_back(0);
  const bool last_solid = !runs->empty() && (runs->size() - 1) % 2 == 1;
  if (!runs->empty() && last_solid == solid) {
    length += runs->back();
    runs->pop_back();
  }
  // Over 2^32-1: max, 0, max, 0, ..., rest keeps the alternation (as common/rle.h writes it).
  while (length > kMax) {
    runs->push_back(uint32_t(kMax));
    runs->push_back(0);
    length -= kMax;
  }
  runs->push_back(uint32_t(length));
}

}  // namespace

void AppendSlabRuns(const std::vector<uint32_t>& slab, std::vector<uint32_t>* into) {
  for (size_t i = 0; i < slab.size(); ++i) PushRun(i % 2 == 1, slab[i], into);
}

VolumeChunker::VolumeChunker(const BitVolume* volume, size_t max_bytes)
    : volume_(volume), max_bytes_(max_bytes == 0 ? 1 : max_bytes) {}

RunsChunk VolumeChunker::Next() {
  assert(!done());
  RunsChunk chunk;
  size_t bytes = 0;
  if (!pending_.empty()) {
    chunk.x_begin = next_x_ - 1;
    chunk.runs = std::move(pending_);
    bytes = pending_bytes_;
    pending_.clear();
  } else {
    chunk.x_begin = next_x_;
    chunk.runs = EncodeRuns(*volume_, next_x_, next_x_ + 1);
    bytes = PackedBytes(chunk.runs);
    ++next_x_;
  }
  chunk.x_end = next_x_;
  while (next_x_ < volume_->dims().x && bytes < max_bytes_) {
    std::vector<uint32_t> slab = EncodeRuns(*volume_, next_x_, next_x_ + 1);
    const size_t slab_bytes = PackedBytes(slab);
    ++next_x_;
    if (bytes + slab_bytes > max_bytes_) {  // starts the next piece instead
      pending_ = std::move(slab);
      pending_bytes_ = slab_bytes;
      break;
    }
    AppendSlabRuns(slab, &chunk.runs);
    bytes += slab_bytes;
    chunk.x_end = next_x_;
  }
  return chunk;
}

}  // namespace voxel::server
