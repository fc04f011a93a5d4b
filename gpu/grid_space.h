// The job's geometry in grid units, snapped: the one representation both backends draw.
//
// Positions are (p - origin) / voxel_size rounded to 1/256 voxel, the subpixel grid of GL
// rasterizers (GL_SUBPIXEL_BITS = 8 on Mesa and NVIDIA). Pre-snapping makes the GPU's own
// snapping a no-op, so coverage is decided by exact integer edge tests on both backends; welded
// vertices snap identically, so watertightness survives.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "common/grid.h"
#include "gpu/mesh_prep.h"

namespace voxel::gpu {

inline constexpr int kSubpixelBits = 8;
inline constexpr double kSubpixelScale = 1 << kSubpixelBits;

// Along axis a the projection plane is (u, v) and the depth is w: a cyclic permutation, so
// X -> (y, z, x), Y -> (z, x, y), Z -> (x, y, z).
inline std::array<int, 3> AxisFrame(int axis) {
  return {(axis + 1) % 3, (axis + 2) % 3, axis};
}

std::vector<glm::vec3> SnappedGridPositions(const PreparedMesh& mesh, const Grid& grid);

}  // namespace voxel::gpu
