// The job's geometry in grid units (voxel (i,j,k) spans [i,i+1) x ...), as both backends draw it.
//
// GL rasterizers snap projected vertices to 1/256 pixel (GL_SUBPIXEL_BITS = 8 on Mesa and
// NVIDIA). The GL vertex shader snaps the two in-plane coordinates itself, exactly (float
// arithmetic on a power-of-two scale), so the rasterizer's own snapping is a no-op and coverage
// is decided by exact integer edge tests; the CPU reference does the same to agree voxel for
// voxel. Depth is not snapped. The CPU's exact mode uses 1/65536 instead.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "common/grid.h"
#include "gpu/mesh_prep.h"

namespace voxel::gpu {

inline constexpr int kGlSubpixelBits = 8;
inline constexpr int kExactSubpixelBits = 16;  // 4096 * 2^16 keeps edge products in int64

// floor(x) and ceil(x) as integers, inline: std::floor is a library call on baseline x86-64,
// and these run per triangle corner and per crossing. Exact wherever the result fits in int64
// (grid and subpixel coordinates are far below that).
inline int64_t FloorToInt(double x) {
  const int64_t i = int64_t(x);  // truncates toward zero
  return i - int64_t(double(i) > x);
}
inline int64_t CeilToInt(double x) {
  const int64_t i = int64_t(x);
  return i + int64_t(double(i) < x);
}

// Round half up, the same in C++ (double) and GLSL (float, exact for |x| < 2^23). `scale` is
// 2^bits; multiplying by a power of two is exact (and much cheaper than ldexp on this hot path).
inline int64_t SnapToSubpixel(double x, double scale) { return FloorToInt(x * scale + 0.5); }

// Along axis a the projection plane is (u, v) and the depth is w: a cyclic permutation, so
// X -> (y, z, x), Y -> (z, x, y), Z -> (x, y, z).
constexpr std::array<int, 3> AxisFrame(int axis) {
  return {(axis + 1) % 3, (axis + 2) % 3, axis};
}

std::vector<glm::vec3> GridPositions(const PreparedMesh& mesh, const Grid& grid);
std::vector<glm::dvec3> GridPositionsExact(const PreparedMesh& mesh, const Grid& grid);

}  // namespace voxel::gpu
