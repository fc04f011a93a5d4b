#include "common/mesh.h"

#include <glm/common.hpp>

namespace voxel {

void Box3::Extend(const glm::dvec3& p) {
  if (empty) {
    min = max = p;
    empty = false;
    return;
  }
  min = glm::min(min, p);
  max = glm::max(max, p);
}

void Box3::Extend(const Box3& other) {
  if (other.empty) return;
  Extend(other.min);
  Extend(other.max);
}

Box3 TriangleBounds(const Mesh& mesh) {
  Box3 box;
  for (const glm::uvec3& t : mesh.triangles)
    for (int c = 0; c < 3; ++c) box.Extend(glm::dvec3(mesh.positions[t[c]]));
  return box;
}

}  // namespace voxel
