#include "server/slab_chunker.h"

#include <algorithm>
#include <limits>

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

constexpr size_t kFirstPieceBytes = 4096;

SlabChunker::SlabChunker(size_t max_bytes)
    : max_bytes_(max_bytes == 0 ? 1 : max_bytes),
      piece_bytes_(std::min(max_bytes_, kFirstPieceBytes)) {}

std::optional<RunsChunk> SlabChunker::Add(uint32_t x, std::vector<uint32_t> slab_runs) {
  const size_t slab_bytes = PackedBytes(slab_runs);
  std::optional<RunsChunk> done;
  if (open_ && open_bytes_ + slab_bytes <= piece_bytes_) {
    AppendSlabRuns(slab_runs, &open_->runs);
    open_->x_end = x + 1;
    open_bytes_ += slab_bytes;
  } else {
    done = std::move(open_);
    if (done) piece_bytes_ = std::min(max_bytes_, piece_bytes_ * 2);
    open_ = RunsChunk{x, x + 1, std::move(slab_runs)};
    open_bytes_ = slab_bytes;
  }
  // A full piece takes no more slabs: it leaves now rather than with the next one.
  if (open_bytes_ >= piece_bytes_ && !done) {
    done = std::move(open_);
    open_.reset();
    piece_bytes_ = std::min(max_bytes_, piece_bytes_ * 2);
  }
  return done;
}

std::optional<RunsChunk> SlabChunker::Flush() {
  std::optional<RunsChunk> done = std::move(open_);
  open_.reset();
  return done;
}

}  // namespace voxel::server
