#include "common/grid.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace voxel {
namespace {

bool Finite(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

}  // namespace

StatusOr<Grid> FitGrid(const Box3& mesh_bounds, const GridOptions& options) {
  Box3 box = options.bounds ? *options.bounds : mesh_bounds;
  if (options.bounds) {
    if (!Finite(box.min) || !Finite(box.max))
      return InvalidArgument("bounds: coordinates must be finite");
    if (!(box.min.x < box.max.x && box.min.y < box.max.y && box.min.z < box.max.z))
      return InvalidArgument("bounds: min must be smaller than max on every axis");
    box.empty = false;
  }
  if (box.empty) return InvalidArgument("mesh: no triangle to voxelize");
  if (!Finite(box.min) || !Finite(box.max)) return InvalidArgument("mesh: non-finite positions");

  const glm::dvec3 size = box.Size();
  const double longest = std::max({size.x, size.y, size.z});
  // Finite corners can still be too far apart for a double (+-1e308): no grid of them exists.
  if (!std::isfinite(longest))
    return InvalidArgument(std::string(options.bounds ? "bounds" : "mesh") +
                           ": the box is too large for a grid (its size overflows)");
  double h = 0.0;
  if (options.voxel_size != 0.0) {
    if (!(options.voxel_size > 0.0) || !std::isfinite(options.voxel_size))
      return InvalidArgument("voxel_size: must be a positive finite number");
    h = options.voxel_size;
  } else {
    if (options.resolution == 0) return InvalidArgument("resolution: must be at least 1");
    if (options.resolution > options.max_dim)
      return InvalidArgument("resolution: " + std::to_string(options.resolution) +
                             " exceeds the limit of " + std::to_string(options.max_dim));
    if (!(longest > 0.0)) return InvalidArgument("mesh: all vertices coincide; give voxel_size");
    h = longest / options.resolution;
  }

  Grid grid;
  grid.voxel_size = h;
  const glm::dvec3 center = (box.min + box.max) * 0.5;
  glm::dvec3 counts;
  for (int a = 0; a < 3; ++a) {
    // The longest axis gets exactly `resolution`; the relative slack absorbs L/h rounding.
    double n = (options.voxel_size == 0.0 && size[a] == longest)
                   ? double(options.resolution)
                   : std::max(1.0, std::ceil(size[a] / h - 1e-9));
    counts[a] = n;
  }
  if (options.cubic) counts = glm::dvec3(std::max({counts.x, counts.y, counts.z}));
  for (int a = 0; a < 3; ++a) {
    const double n = counts[a] + 2.0 * options.padding;
    if (n > options.max_dim) {
      // n can be far beyond any integer type (a voxel size of 1e-150): print it as a double.
      char needs[32];
      std::snprintf(needs, sizeof needs, "%.0f", n);
      return InvalidArgument("grid: axis " + std::string(1, "xyz"[a]) + " needs " + needs +
                             " voxels, over the limit of " + std::to_string(options.max_dim));
    }
    grid.dims[a] = uint32_t(n);
    grid.origin[a] = center[a] - 0.5 * n * h;
  }
  if (grid.VoxelCount() > options.max_voxels)
    return ResourceExhausted("grid: " + std::to_string(grid.dims.x) + "x" + std::to_string(grid.dims.y) +
                             "x" + std::to_string(grid.dims.z) + " voxels exceed the limit of " +
                             std::to_string(options.max_voxels) + " voxels");
  return grid;
}

}  // namespace voxel
