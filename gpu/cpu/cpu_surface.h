// Conservative surface voxelization on the CPU: every voxel whose closed box a triangle touches.
#pragma once

#include <vector>

#include <glm/vec3.hpp>

#include "common/bit_volume.h"

namespace voxel::gpu {

// `positions` in grid units. ORs into *surface; voxels decided within 1e-5 voxel of the
// separating plane are also ORed into *ties when it is not null.
void SurfaceVoxelsCpu(const std::vector<glm::dvec3>& positions,
                      const std::vector<glm::uvec3>& triangles, unsigned threads,
                      BitVolume* surface, BitVolume* ties);

}  // namespace voxel::gpu
