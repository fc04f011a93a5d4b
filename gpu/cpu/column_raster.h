// Which columns of axis `axis` a triangle covers, and where it crosses them: the coverage rule
// of slice_backend.h (integer edge functions on the 1/256 subpixel grid, fill rule for centers
// on an edge) evaluated exactly. Shared by the CPU solid and leak computations.
#pragma once

#include <cstdint>

#include <glm/vec3.hpp>

namespace voxel::gpu {

struct ColumnHit {
  uint32_t i, j;        // column (u, v) indices
  double depth;         // crossing position along w, grid units
  double depth_tolerance;  // how far GL's float interpolation may put it
  bool on_edge;         // the center lies exactly on an edge: the fill rule decided
  bool front;           // counter-clockwise in (u, v) after snapping: normal along +w (GL front)
};

// `p` are the triangle's grid positions in (x, y, z) (float, as GL gets them, or double for
// the exact mode); in-plane coordinates are snapped to 2^-subpixel_bits; columns are limited
// to [0, nu) x [0, nv). Calls fn(const ColumnHit&, bool covered) for every covered column, and
// with covered == false for columns on an edge the fill rule gave away (ties to account).
template <typename Vec, typename Fn>
void RasterizeColumns(int axis, const Vec p[3], int subpixel_bits, uint32_t nu, uint32_t nv, Fn&& fn);

}  // namespace voxel::gpu

#include "gpu/cpu/column_raster_impl.h"
