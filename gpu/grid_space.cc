#include "gpu/grid_space.h"

namespace voxel::gpu {

std::vector<glm::vec3> GridPositions(const PreparedMesh& mesh, const Grid& grid) {
  std::vector<glm::vec3> out(mesh.positions.size());
  for (size_t i = 0; i < out.size(); ++i) out[i] = glm::vec3(grid.ToGrid(glm::dvec3(mesh.positions[i])));
  return out;
}

std::vector<glm::dvec3> GridPositionsExact(const PreparedMesh& mesh, const Grid& grid) {
  std::vector<glm::dvec3> out(mesh.positions.size());
  for (size_t i = 0; i < out.size(); ++i) out[i] = grid.ToGrid(glm::dvec3(mesh.positions[i]));
  return out;
}

}  // namespace voxel::gpu
