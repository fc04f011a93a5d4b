// What one voxelization job asks for, independent of where it runs: the grid and the engine's
// options. The CLI and the load client fill it from flags; it becomes the wire options for a
// server, or the grid and engine options for an in-process run, the same way for both, so that
// --server and --local give the same voxels.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "common/grid.h"
#include "common/mesh.h"
#include "gpu/voxelizer.h"
#include "voxelizer/v1/voxelizer.pb.h"

namespace voxel::client {

struct JobSettings {
  uint32_t resolution = 0;       // voxels along the longest side; or voxel_size > 0 instead
  double voxel_size = 0.0;
  std::optional<Box3> bounds;    // explicit box, else the mesh's
  uint32_t padding = 0;
  bool cubic = false;            // nx == ny == nz (binvox needs it)
  gpu::VoxelizeOptions engine;   // method, mode, vote, grouping, batching
};

voxelizer::v1::VoxelizeOptions ToWireOptions(const JobSettings& settings, const std::string& label);
GridOptions ToGridOptions(const JobSettings& settings);

}  // namespace voxel::client
