// The voxel grid: dims, origin (min corner of voxel (0,0,0)) and one cubic voxel size.
// Voxel (i,j,k) has its center at origin + (i+0.5, j+0.5, k+0.5) * voxel_size.
#pragma once

#include <cstdint>
#include <optional>

#include <glm/vec3.hpp>

#include "common/mesh.h"
#include "common/status.h"

namespace voxel {

struct Grid {
  glm::uvec3 dims{0};
  glm::dvec3 origin{0.0};
  double voxel_size = 0.0;
  // Non-zero for a window of a larger grid (the engine crops a job to its mesh): voxel (i,j,k)
  // here is voxel (i,j,k) + offset of the grid whose corner is `origin`. ToGrid subtracts it
  // exactly, so a window's voxels are bit for bit those of the larger grid. Zero in every grid
  // that leaves the engine.
  glm::uvec3 offset{0};

  uint64_t VoxelCount() const { return uint64_t(dims.x) * dims.y * dims.z; }
  glm::dvec3 Center(uint32_t i, uint32_t j, uint32_t k) const {
    return origin + (glm::dvec3(i, j, k) + glm::dvec3(offset) + 0.5) * voxel_size;
  }
  // World position -> continuous grid coordinates (voxel (i,j,k) spans [i,i+1) x ...).
  glm::dvec3 ToGrid(const glm::dvec3& p) const {
    return (p - origin) / voxel_size - glm::dvec3(offset);
  }
};

struct GridOptions {
  uint32_t resolution = 128;       // voxels along the longest side of the box (when voxel_size == 0)
  double voxel_size = 0.0;         // > 0: use this size instead of resolution
  std::optional<Box3> bounds;      // explicit box to voxelize (like binvox -bb); else the mesh's
  uint32_t padding = 0;            // empty voxels added on every side
  bool cubic = false;              // make nx == ny == nz (binvox needs it); the box stays centered
  uint32_t max_dim = 4096;         // refuse grids with a longer axis
  // Refuse grids with more voxels (RESOURCE_EXHAUSTED). What a job then holds is
  // gpu::JobVolumeBytes (gpu/voxelizer.h).
  uint64_t max_voxels = uint64_t(1) << 31;
};

// Fits a grid around `mesh_bounds` (or options.bounds). Along the longest axis the box spans
// exactly `resolution` voxels; shorter axes get the fewest voxels that cover the box, centered.
// Errors: INVALID_ARGUMENT naming the option (zero/negative/non-finite sizes, empty box, an
// axis over max_dim); RESOURCE_EXHAUSTED when the grid has more than max_voxels voxels.
StatusOr<Grid> FitGrid(const Box3& mesh_bounds, const GridOptions& options);

}  // namespace voxel
