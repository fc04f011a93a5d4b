// Synthesis of the three axes: the paper's 2-of-3 majority, or the leak-aware vote.
#pragma once

#include <array>

#include "common/bit_volume.h"

namespace voxel::gpu {

// One axis's evidence, accumulated pass by pass.
//  solid: OR of the parity of every group that did not leak in that column (for the plain vote:
//         of every group);
//  leak:  the columns where some open group crosses its surface an odd number of times
//         (MakeColumnMask layout); full, half: in those columns, the leaking groups' signed
//         estimate of the winding number (below). The three are valid only once `leaked`.
// Kept across jobs by the engine, so that hundreds of MiB are not mapped anew for each job.
struct AxisVotes {
  BitVolume solid;
  BitVolume leak;
  BitVolume full;  // estimate >= 1
  BitVolume half;  // estimate == 1/2
  bool leaked = false;

  // Sizes `solid` for `grid_dims` and clears everything.
  void Reset(glm::uvec3 grid_dims);
};

// Adds an open group's pass drawn in two halves: `exits` = parity of its front-facing
// crossings (normal along +axis), `entries` = of its back-facing ones, with their per-column
// totals. Where the total is even the parity goes to `solid`; where it is odd the column is a
// leak and the group estimates its winding number from the two ends of the column as
// w = ((entries - exits before the voxel) + (exits - entries after it)) / 2, taking each
// parity as a count (exact for the one or two crossings typical of a hole).
void AccumulateOpenPass(int axis, const BitVolume& exits, const BitVolume& entries,
                        const BitVolume& odd_exits, const BitVolume& odd_entries, AxisVotes* votes);

// Bits over y of row (x, z) of a column mask of `axis` (MakeColumnMask layout): all zero for an
// empty mask; the last word masked by `last_mask`.
void ExpandColumnRow(const BitVolume& mask, int axis, uint32_t x, uint32_t z, size_t row_words,
                     uint64_t last_mask, uint64_t* out);

// Plain: solid where at least 2 of the 3 axes' `solid` say so.
void VotePlain(const std::array<AxisVotes, 3>& axes, BitVolume* out);

// 2 of 3, bit by bit.
inline uint64_t Majority(uint64_t a, uint64_t b, uint64_t c) { return (a & b) | (a & c) | (b & c); }

// The leak-aware vote below for 64 voxels: per axis its solid, leak, full and half bits.
inline uint64_t LeakAwareVoteWord(const uint64_t solid[3], const uint64_t leak[3],
                                  const uint64_t full[3], const uint64_t half[3]) {
  uint64_t known[3], f[3], h[3];
  for (int a = 0; a < 3; ++a) {
    known[a] = solid[a] | ~leak[a];
    f[a] = solid[a] | (~known[a] & full[a]);  // counts 1
    h[a] = ~known[a] & ~full[a] & half[a];    // counts 1/2
  }
  const uint64_t two_known = Majority(known[0], known[1], known[2]);
  const uint64_t all_known = known[0] & known[1] & known[2];
  const uint64_t two_solid = Majority(solid[0], solid[1], solid[2]);
  const uint64_t any_solid = solid[0] | solid[1] | solid[2];
  const uint64_t by_known = two_solid | (any_solid & ~all_known);
  // Mean of the three values >= 1/2: two ones, a one and a half, or three halves.
  const uint64_t by_estimate = Majority(f[0], f[1], f[2]) |
                               ((f[0] | f[1] | f[2]) & (h[0] | h[1] | h[2])) | (h[0] & h[1] & h[2]);
  return (two_known & by_known) | (~two_known & by_estimate);
}

// Leak-aware: an axis is unknown at a voxel when it is not solid there and its column leaked.
// With 2 or 3 axes known, solid when at least half of them say so (2 of 3, 1 of 2). With at most
// one known, the axes' winding estimates decide (known solid 1, known empty 0, unknown: its
// estimate clamped to [0, 1]): solid when their mean is at least 1/2.
void VoteLeakAware(const std::array<AxisVotes, 3>& axes, BitVolume* out);

}  // namespace voxel::gpu
