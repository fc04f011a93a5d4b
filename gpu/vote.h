// Synthesis of the three axes: the paper's 2-of-3 majority, or the leak-aware vote.
#pragma once

#include <array>

#include "common/bit_volume.h"

namespace voxel::gpu {

// Per axis: `solid` = OR of the parity of every group that did not leak in that column;
// `raw` = OR over all groups (the paper's value); `leak` = the columns where some group's
// crossing count was odd, in MakeColumnMask layout (empty volume when nothing leaked).
struct AxisVotes {
  BitVolume solid;
  BitVolume raw;   // empty (dims 0) when equal to solid, i.e. nothing leaked
  BitVolume leak;  // empty when nothing leaked
};

// Plain: solid where at least 2 of the 3 `raw` (or `solid`) axes say so.
// Leak-aware: an axis is unknown at a voxel when it is not solid there and its column leaked;
// solid when at least half the known axes say so (2 of 3, 1 of 2, 1 of 1); where no axis is
// known, the plain vote decides.
void VotePlain(const std::array<AxisVotes, 3>& axes, BitVolume* out);
void VoteLeakAware(const std::array<AxisVotes, 3>& axes, BitVolume* out);

}  // namespace voxel::gpu
