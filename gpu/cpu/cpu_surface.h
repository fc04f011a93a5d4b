// Conservative surface voxelization on the CPU: every voxel whose closed box a triangle touches.
#pragma once

#include <vector>

#include <glm/vec3.hpp>

#include "common/bit_volume.h"
#include "common/status.h"

namespace voxel::gpu {

class CancelToken;

// `positions` in grid units. ORs into *surface; voxels decided within 1e-5 voxel of the
// separating plane are also ORed into *ties when it is not null. `cancel` is checked every
// few hundred triangles (a huge surface job stops within milliseconds): its CANCELLED or
// DEADLINE_EXCEEDED, with *surface partly made.
Status SurfaceVoxelsCpu(const std::vector<glm::dvec3>& positions,
                        const std::vector<glm::uvec3>& triangles, unsigned threads,
                        BitVolume* surface, BitVolume* ties, const CancelToken& cancel);

}  // namespace voxel::gpu
