#include "tests/support/shapes.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <utility>

#include <glm/geometric.hpp>

namespace voxel {
namespace {

void AddQuad(Mesh& m, uint32_t a, uint32_t b, uint32_t c, uint32_t d) {
  m.triangles.emplace_back(a, b, c);
  m.triangles.emplace_back(a, c, d);
}

}  // namespace

Mesh MakeBox(const glm::dvec3& min, const glm::dvec3& max) {
  Mesh m;
  // Corner i has bit 0 = x, bit 1 = y, bit 2 = z at the max side.
  for (uint32_t i = 0; i < 8; ++i)
    m.positions.emplace_back(i & 1 ? max.x : min.x, i & 2 ? max.y : min.y, i & 4 ? max.z : min.z);
  for (int face = 0; face < 6; ++face) {
    const int a = face / 2, u = (a + 1) % 3, v = (a + 2) % 3;
    const uint32_t side = face % 2 ? 1u << a : 0u;
    const uint32_t c00 = side, c10 = side | 1u << u, c11 = side | 1u << u | 1u << v,
                   c01 = side | 1u << v;
    // e_u x e_v = e_a, so (00, 10, 11, 01) faces +a; the min side needs the reverse.
    if (face % 2)
      AddQuad(m, c00, c10, c11, c01);
    else
      AddQuad(m, c00, c01, c11, c10);
  }
  return m;
}

Mesh MakeBoxWithoutFace(const glm::dvec3& min, const glm::dvec3& max, BoxFace face) {
  return RemoveTriangles(MakeBox(min, max), 2 * uint32_t(face), 2);
}

Mesh MakeTorus(const glm::dvec3& center, double major_radius, double minor_radius,
               uint32_t segments, uint32_t sides) {
  segments = std::max(segments, 3u);
  sides = std::max(sides, 3u);
  Mesh m;
  const double pi = std::numbers::pi;
  for (uint32_t i = 0; i < segments; ++i) {
    const double u = 2 * pi * i / segments;
    for (uint32_t j = 0; j < sides; ++j) {
      const double v = 2 * pi * j / sides;
      const double rho = major_radius + minor_radius * std::cos(v);
      m.positions.emplace_back(center + glm::dvec3(rho * std::cos(u), rho * std::sin(u),
                                                   minor_radius * std::sin(v)));
    }
  }
  auto at = [&](uint32_t i, uint32_t j) { return (i % segments) * sides + j % sides; };
  // dp/du x dp/dv points away from the tube's core, so (u, v)-ordered quads face outward.
  for (uint32_t i = 0; i < segments; ++i)
    for (uint32_t j = 0; j < sides; ++j)
      AddQuad(m, at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
  return m;
}

Mesh MakeIcosphere(const glm::dvec3& center, double radius, uint32_t subdivisions) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<glm::dvec3> unit = {{-1, t, 0}, {1, t, 0},  {-1, -t, 0}, {1, -t, 0},
                                  {0, -1, t}, {0, 1, t},  {0, -1, -t}, {0, 1, -t},
                                  {t, 0, -1}, {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  for (glm::dvec3& p : unit) p = glm::normalize(p);
  std::vector<glm::uvec3> faces = {
      {0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
      {3, 8, 9},  {4, 9, 5},  {2, 4, 11},  {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (uint32_t level = 0; level < subdivisions; ++level) {
    // Shared midpoints keep the subdivided mesh welded (and so closed).
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> midpoint;
    auto mid = [&](uint32_t a, uint32_t b) {
      auto [it, inserted] = midpoint.try_emplace({std::min(a, b), std::max(a, b)}, 0u);
      if (inserted) {
        it->second = uint32_t(unit.size());
        unit.push_back(glm::normalize(unit[a] + unit[b]));
      }
      return it->second;
    };
    std::vector<glm::uvec3> finer;
    finer.reserve(faces.size() * 4);
    for (const glm::uvec3& f : faces) {
      const uint32_t ab = mid(f.x, f.y), bc = mid(f.y, f.z), ca = mid(f.z, f.x);
      finer.emplace_back(f.x, ab, ca);
      finer.emplace_back(f.y, bc, ab);
      finer.emplace_back(f.z, ca, bc);
      finer.emplace_back(ab, bc, ca);
    }
    faces = std::move(finer);
  }
  Mesh m;
  for (const glm::dvec3& p : unit) m.positions.emplace_back(center + radius * p);
  m.triangles = std::move(faces);
  return m;
}

void AppendMesh(Mesh& into, const Mesh& part) {
  const uint32_t offset = uint32_t(into.positions.size());
  into.positions.insert(into.positions.end(), part.positions.begin(), part.positions.end());
  for (const glm::uvec3& t : part.triangles) into.triangles.push_back(t + offset);
}

Mesh Unweld(const Mesh& mesh) {
  Mesh m;
  for (const glm::uvec3& t : mesh.triangles) {
    const uint32_t base = uint32_t(m.positions.size());
    for (int c = 0; c < 3; ++c) m.positions.push_back(mesh.positions[t[c]]);
    m.triangles.emplace_back(base, base + 1, base + 2);
  }
  return m;
}

Mesh RemoveTriangles(const Mesh& mesh, uint32_t first, uint32_t count) {
  Mesh m;
  m.positions = mesh.positions;
  for (uint32_t i = 0; i < mesh.triangles.size(); ++i)
    if (i < first || i - first >= count) m.triangles.push_back(mesh.triangles[i]);
  return m;
}

}  // namespace voxel
