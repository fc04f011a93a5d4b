// Pieces of the RLE codec exposed only so that tests can reach cases the dims limit hides.
#pragma once

#include <cstdint>
#include <limits>

namespace voxel::internal {

inline constexpr uint64_t kMaxRun = std::numeric_limits<uint32_t>::max();

// Entries a run of `length` voxels takes on the wire: a run longer than 2^32-1 becomes
// max, 0, max, 0, ..., rest, the empty runs of the other value keeping the alternation.
constexpr uint64_t RunEntries(uint64_t length) {
  return length > kMaxRun ? 1 + 2 * ((length - 1) / kMaxRun) : 1;
}

// Writes the RunEntries(length) entries of one run at `out`; returns one past the last.
uint32_t* WriteRun(uint64_t length, uint32_t* out);

}  // namespace voxel::internal
