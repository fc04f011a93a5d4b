// A triangle soup as it arrives from a file or the wire: positions and index triples.
// Nothing is assumed about it (it may be open, non-manifold, degenerate, unwelded).
#pragma once

#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

namespace voxel {

struct Mesh {
  std::vector<glm::vec3> positions;
  std::vector<glm::uvec3> triangles;  // indices into positions
};

struct Box3 {
  glm::dvec3 min{0.0};
  glm::dvec3 max{0.0};
  bool empty = true;

  void Extend(const glm::dvec3& p);
  void Extend(const Box3& other);
  glm::dvec3 Size() const { return empty ? glm::dvec3(0.0) : max - min; }
};

// Bounding box of the vertices that some triangle uses (unreferenced vertices do not count:
// real files carry stray vertices far from the model). Empty when there is no triangle.
Box3 TriangleBounds(const Mesh& mesh);

}  // namespace voxel
