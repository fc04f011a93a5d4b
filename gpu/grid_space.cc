#include "gpu/grid_space.h"

#include <cmath>

namespace voxel::gpu {

std::vector<glm::vec3> SnappedGridPositions(const PreparedMesh& mesh, const Grid& grid) {
  std::vector<glm::vec3> out(mesh.positions.size());
  for (size_t i = 0; i < out.size(); ++i) {
    const glm::dvec3 g = grid.ToGrid(glm::dvec3(mesh.positions[i]));
    for (int a = 0; a < 3; ++a)
      out[i][a] = float(std::nearbyint(g[a] * kSubpixelScale) / kSubpixelScale);
  }
  return out;
}

}  // namespace voxel::gpu
