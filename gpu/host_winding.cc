#include "gpu/host_winding.h"

#include <algorithm>
#include <thread>

#include "gpu/cpu/crossing_sweep.h"
#include "gpu/grid_space.h"

namespace voxel::gpu {

Status RefineGlSolidByWinding(const PreparedMesh& mesh, const PassPlan& plan,
                              const std::vector<glm::vec3>& positions, const Grid& grid,
                              const std::array<const BitVolume*, 3>& leaks,
                              const CancelToken& cancel, BitVolume* solid, WindingCounts* counts) {
  const std::vector<glm::dvec3> exact_positions(positions.begin(), positions.end());
  SweepInput input;
  input.mesh = &mesh;
  input.plan = &plan;
  input.positions = &exact_positions;
  input.subpixel_bits = kGlSubpixelBits;
  input.grid = grid;
  input.threads = std::max(1u, std::thread::hardware_concurrency());
  return RefineSolidByWinding(input, leaks, cancel, solid, counts);
}

}  // namespace voxel::gpu
