// Pass batching: groups whose voxel boxes are disjoint share one draw.
//
// Each closed group's parity is clipped to its own voxel box along the scan axis, so in any
// column the bit ranges of groups in one pass never overlap and XOR equals OR. Open groups can
// leak outside their box, so each gets a pass of its own, unclipped. Passes are the colours of
// a greedy colouring of the box-overlap graph, not one per group.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "common/grid.h"
#include "gpu/mesh_prep.h"

namespace voxel::gpu {

// The voxels whose centers lie in a group's box: [lo, hi) per axis (hi > lo; may be empty
// when a thin group falls between centers, then lo == hi).
struct VoxelBox {
  glm::uvec3 lo{0};
  glm::uvec3 hi{0};
};

struct Pass {
  std::vector<uint32_t> groups;  // indices into PreparedMesh::groups
  bool open = false;             // a single open group: unclipped, leak flags wanted
};

struct PassPlan {
  std::vector<VoxelBox> boxes;  // per group
  std::vector<Pass> passes;
};

VoxelBox VoxelBoxOf(const Box3& bounds, const Grid& grid);

// The voxels a job can set when its mesh lies in `bounds`: those whose centers lie in the box,
// and one more on every side for surface voxels (a voxel's box reaches half a voxel past its
// center), clamped to the grid. Beyond it the columns hold no crossing, or only crossings
// already behind them.
VoxelBox JobWindow(const Box3& bounds, const Grid& grid);

// batching == false: one pass per group (the paper's cost), for comparison.
PassPlan PlanPasses(const PreparedMesh& mesh, const Grid& grid, bool batching);

}  // namespace voxel::gpu
