#include "gpu/pass_plan.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <glm/common.hpp>

namespace voxel::gpu {
namespace {

// Boxes closer than this (in voxels) conflict: the rasterizer snaps vertices to 1/256 voxel,
// so a group can reach a column center that its exact box just misses.
constexpr double kConflictMargin = 0.01;

bool Empty(const VoxelBox& b) {
  return b.lo.x >= b.hi.x || b.lo.y >= b.hi.y || b.lo.z >= b.hi.z;
}

bool Overlap(const VoxelBox& a, const VoxelBox& b) {
  for (int c = 0; c < 3; ++c)
    if (a.lo[c] >= b.hi[c] || b.lo[c] >= a.hi[c]) return false;
  return true;
}

VoxelBox Expanded(const Box3& bounds, const Grid& grid) {
  Box3 grown = bounds;
  grown.min -= kConflictMargin * grid.voxel_size;
  grown.max += kConflictMargin * grid.voxel_size;
  return VoxelBoxOf(grown, grid);
}

// Conflict lists by sort-and-sweep along x: only boxes whose x ranges overlap are compared,
// which is near-linear for the scattered parts of real assemblies.
std::vector<std::vector<uint32_t>> Conflicts(const std::vector<uint32_t>& ids,
                                             const std::vector<VoxelBox>& boxes,
                                             size_t group_count) {
  std::vector<std::vector<uint32_t>> conflicts(group_count);
  std::vector<uint32_t> by_x = ids;
  std::sort(by_x.begin(), by_x.end(), [&](uint32_t a, uint32_t b) {
    return boxes[a].lo.x != boxes[b].lo.x ? boxes[a].lo.x < boxes[b].lo.x : a < b;
  });
  std::vector<uint32_t> active;
  for (uint32_t g : by_x) {
    const VoxelBox& box = boxes[g];
    std::erase_if(active, [&](uint32_t o) { return boxes[o].hi.x <= box.lo.x; });
    for (uint32_t o : active) {
      if (!Overlap(box, boxes[o])) continue;
      conflicts[g].push_back(o);
      conflicts[o].push_back(g);
    }
    active.push_back(g);
  }
  return conflicts;
}

}  // namespace

VoxelBox VoxelBoxOf(const Box3& bounds, const Grid& grid) {
  VoxelBox box;
  if (bounds.empty) return box;
  const glm::dvec3 b0 = grid.ToGrid(bounds.min);
  const glm::dvec3 b1 = grid.ToGrid(bounds.max);
  for (int a = 0; a < 3; ++a) {
    const double n = grid.dims[a];
    // Clamping in double first keeps huge or NaN coordinates out of the integer conversion.
    const double lo = std::clamp(std::ceil(b0[a] - 0.5), 0.0, n);
    const double hi = std::clamp(std::floor(b1[a] - 0.5) + 1.0, 0.0, n);
    box.lo[a] = std::isnan(lo) ? 0u : uint32_t(lo);
    box.hi[a] = std::max(box.lo[a], std::isnan(hi) ? 0u : uint32_t(hi));
  }
  return box;
}

VoxelBox JobWindow(const Box3& bounds, const Grid& grid) {
  VoxelBox window = VoxelBoxOf(bounds, grid);
  if (bounds.empty) return window;
  window.lo = glm::max(window.lo, glm::uvec3(1)) - glm::uvec3(1);
  window.hi = glm::min(window.hi + glm::uvec3(1), grid.dims);
  return window;
}

PassPlan PlanPasses(const PreparedMesh& mesh, const Grid& grid, bool batching) {
  PassPlan plan;
  const size_t n = mesh.groups.size();
  plan.boxes.reserve(n);
  for (const Group& g : mesh.groups) plan.boxes.push_back(VoxelBoxOf(g.bounds, grid));

  if (!batching) {
    for (uint32_t g = 0; g < n; ++g) plan.passes.push_back(Pass{{g}, !mesh.groups[g].closed});
    return plan;
  }

  // Closed groups that can reach a voxel take part in the colouring; one whose box holds no
  // voxel center is clipped to nothing, so it conflicts with nobody.
  std::vector<uint32_t> colourable;
  std::vector<VoxelBox> grown(n);
  for (uint32_t g = 0; g < n; ++g) {
    if (!mesh.groups[g].closed || Empty(plan.boxes[g])) continue;
    grown[g] = Expanded(mesh.groups[g].bounds, grid);
    colourable.push_back(g);
  }
  const std::vector<std::vector<uint32_t>> conflicts = Conflicts(colourable, grown, n);

  // Greedy colouring, biggest groups first: they are the likeliest to conflict, and giving
  // them the low colours tends to keep the colour count small.
  std::vector<uint32_t> order;
  for (uint32_t g = 0; g < n; ++g)
    if (mesh.groups[g].closed) order.push_back(g);
  std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
    return mesh.groups[a].triangle_count > mesh.groups[b].triangle_count;
  });
  constexpr uint32_t kUncoloured = ~uint32_t(0);
  std::vector<uint32_t> colour(n, kUncoloured);
  std::vector<uint32_t> taken_by;  // colour -> last group that saw it on a neighbour
  uint32_t colour_count = 0;
  for (uint32_t g : order) {
    for (uint32_t o : conflicts[g])
      if (colour[o] != kUncoloured) taken_by[colour[o]] = g;
    uint32_t c = 0;
    while (c < colour_count && taken_by[c] == g) ++c;
    if (c == colour_count) {
      ++colour_count;
      taken_by.push_back(kUncoloured);
    }
    colour[g] = c;
  }

  plan.passes.resize(colour_count);
  for (uint32_t g = 0; g < n; ++g)
    if (colour[g] != kUncoloured) plan.passes[colour[g]].groups.push_back(g);
  for (uint32_t g = 0; g < n; ++g)
    if (!mesh.groups[g].closed) plan.passes.push_back(Pass{{g}, true});
  return plan;
}

}  // namespace voxel::gpu
