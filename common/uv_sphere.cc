#include "common/uv_sphere.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace voxel {

Mesh MakeUvSphere(const glm::dvec3& center, double radius, uint32_t segments, uint32_t rings) {
  segments = std::max(segments, 3u);
  rings = std::max(rings, 2u);
  Mesh m;
  const double pi = std::numbers::pi;
  m.positions.emplace_back(center + glm::dvec3(0, 0, radius));
  for (uint32_t r = 1; r < rings; ++r) {
    const double theta = pi * r / rings;
    for (uint32_t s = 0; s < segments; ++s) {
      const double phi = 2 * pi * s / segments;
      m.positions.emplace_back(center + radius * glm::dvec3(std::sin(theta) * std::cos(phi),
                                                            std::sin(theta) * std::sin(phi),
                                                            std::cos(theta)));
    }
  }
  const uint32_t bottom = uint32_t(m.positions.size());
  m.positions.emplace_back(center - glm::dvec3(0, 0, radius));

  auto at = [&](uint32_t ring, uint32_t s) { return 1 + (ring - 1) * segments + s % segments; };
  for (uint32_t s = 0; s < segments; ++s) m.triangles.emplace_back(0, at(1, s), at(1, s + 1));
  for (uint32_t r = 1; r + 1 < rings; ++r)
    for (uint32_t s = 0; s < segments; ++s) {
      m.triangles.emplace_back(at(r, s), at(r + 1, s), at(r + 1, s + 1));
      m.triangles.emplace_back(at(r, s), at(r + 1, s + 1), at(r, s + 1));
    }
  for (uint32_t s = 0; s < segments; ++s)
    m.triangles.emplace_back(at(rings - 1, s), bottom, at(rings - 1, s + 1));
  return m;
}

}  // namespace voxel
