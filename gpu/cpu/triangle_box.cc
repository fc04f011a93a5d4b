#include "gpu/cpu/triangle_box.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

namespace voxel::gpu {

bool TriangleOverlapsBox(const glm::dvec3& center, double half, const glm::dvec3& a,
                         const glm::dvec3& b, const glm::dvec3& c, double* margin) {
  const glm::dvec3 v[3] = {a - center, b - center, c - center};
  const glm::dvec3 e[3] = {v[1] - v[0], v[2] - v[1], v[0] - v[2]};
  // Largest normalized gap over all axes: > 0 separated, <= 0 overlapping; near 0 a tie.
  double decisive = -INFINITY;
  auto test = [&](const glm::dvec3& axis) {
    const double len = glm::length(axis);
    if (len == 0.0) return;  // parallel edges: this axis is no test
    const double p0 = glm::dot(v[0], axis), p1 = glm::dot(v[1], axis), p2 = glm::dot(v[2], axis);
    const double r = half * (std::abs(axis.x) + std::abs(axis.y) + std::abs(axis.z));
    const double lo = std::min({p0, p1, p2}), hi = std::max({p0, p1, p2});
    const double gap = std::max(lo - r, -r - hi);  // > 0: separated along this axis
    decisive = std::max(decisive, gap / len);
  };
  for (int i = 0; i < 3; ++i) {
    glm::dvec3 unit(0.0);
    unit[i] = 1.0;
    test(unit);
    for (int j = 0; j < 3; ++j) test(glm::cross(unit, e[j]));
  }
  test(glm::cross(e[0], e[1]));
  if (margin) *margin = std::abs(decisive);
  return decisive <= 0.0;
}

}  // namespace voxel::gpu
