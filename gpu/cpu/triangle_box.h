// Exact triangle / axis-aligned box overlap (separating axis test, Akenine-Moller 2001).
// Boxes are closed: a triangle touching a face counts. `margin` reports how far the closest
// separating (or least-overlapping) axis is from deciding the other way, for tie accounting.
#pragma once

#include <glm/vec3.hpp>

namespace voxel::gpu {

// Triangle (a, b, c) against the box centered at `center` with half size `half` on each axis.
bool TriangleOverlapsBox(const glm::dvec3& center, double half, const glm::dvec3& a,
                         const glm::dvec3& b, const glm::dvec3& c, double* margin = nullptr);

}  // namespace voxel::gpu
