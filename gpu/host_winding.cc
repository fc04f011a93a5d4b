#include "gpu/host_winding.h"

#include <algorithm>
#include <thread>
#include <vector>

#include "gpu/cpu/crossing_sweep.h"
#include "gpu/grid_space.h"

namespace voxel::gpu {

Status RefineSolidOnHost(const PreparedMesh& mesh, const PassPlan& plan, const Grid& grid,
                         bool exact_geometry, const std::array<const BitVolume*, 3>& leaks,
                         const CancelToken& cancel, BitVolume* solid, WindingCounts* counts) {
  std::vector<glm::dvec3> positions;
  if (exact_geometry) {
    positions = GridPositionsExact(mesh, grid);
  } else {
    const std::vector<glm::vec3> rounded = GridPositions(mesh, grid);
    positions.assign(rounded.begin(), rounded.end());
  }
  SweepInput input;
  input.mesh = &mesh;
  input.plan = &plan;
  input.positions = &positions;
  input.subpixel_bits = exact_geometry ? kExactSubpixelBits : kGlSubpixelBits;
  input.grid = grid;
  input.threads = std::max(1u, std::thread::hardware_concurrency());
  return RefineSolidByWinding(input, leaks, cancel, solid, counts);
}

}  // namespace voxel::gpu
