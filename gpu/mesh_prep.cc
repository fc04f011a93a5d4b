#include "gpu/mesh_prep.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <unordered_map>
#include <utility>

#include <glm/geometric.hpp>

namespace voxel::gpu {
namespace {

constexpr uint32_t kNone = ~uint32_t(0);

class UnionFind {
 public:
  explicit UnionFind(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0u); }
  uint32_t Find(uint32_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];  // path halving keeps it near-linear without recursion
      x = parent_[x];
    }
    return x;
  }
  void Union(uint32_t a, uint32_t b) {
    a = Find(a);
    b = Find(b);
    // The smaller index wins so that roots do not depend on the order of the unions.
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<uint32_t> parent_;
};

struct PositionKey {
  uint32_t bits[3];
  bool operator==(const PositionKey& o) const {
    return bits[0] == o.bits[0] && bits[1] == o.bits[1] && bits[2] == o.bits[2];
  }
};

struct PositionKeyHash {
  size_t operator()(const PositionKey& k) const {
    uint64_t h = k.bits[0] * 0x9E3779B97F4A7C15ull;
    h ^= (h >> 29) + k.bits[1] * 0xBF58476D1CE4E5B9ull;
    h ^= (h >> 31) + k.bits[2] * 0x94D049BB133111EBull;
    return size_t(h ^ (h >> 32));
  }
};

PositionKey KeyOf(const glm::vec3& p) {
  PositionKey key;
  for (int c = 0; c < 3; ++c) {
    // -0.0 and 0.0 are the same point; only the bits would tell them apart.
    const float v = p[c] == 0.0f ? 0.0f : p[c];
    std::memcpy(&key.bits[c], &v, sizeof(v));
  }
  return key;
}

bool Finite(const glm::vec3& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
}

uint64_t EdgeKey(uint32_t a, uint32_t b) {
  return a < b ? (uint64_t(a) << 32 | b) : (uint64_t(b) << 32 | a);
}

// Valid, welded, non-degenerate triangles in input order, indexing `positions`.
struct Welded {
  std::vector<glm::vec3> positions;
  std::vector<glm::uvec3> triangles;
};

Welded WeldAndFilter(const Mesh& mesh, PreparedMesh& out) {
  Welded w;
  std::unordered_map<PositionKey, uint32_t, PositionKeyHash> ids;
  ids.reserve(mesh.positions.size());
  // Input index -> welded index, so each input vertex is hashed once however often it is used.
  std::vector<uint32_t> remap(mesh.positions.size(), kNone);
  auto weld = [&](uint32_t i) {
    if (remap[i] != kNone) return remap[i];
    auto [it, inserted] = ids.try_emplace(KeyOf(mesh.positions[i]), uint32_t(w.positions.size()));
    if (inserted) w.positions.push_back(mesh.positions[i]);
    return remap[i] = it->second;
  };

  const size_t n = mesh.positions.size();
  w.triangles.reserve(mesh.triangles.size());
  for (const glm::uvec3& t : mesh.triangles) {
    if (t.x >= n || t.y >= n || t.z >= n || !Finite(mesh.positions[t.x]) ||
        !Finite(mesh.positions[t.y]) || !Finite(mesh.positions[t.z])) {
      ++out.dropped_invalid;
      continue;
    }
    const glm::uvec3 wt(weld(t.x), weld(t.y), weld(t.z));
    bool degenerate = wt.x == wt.y || wt.y == wt.z || wt.x == wt.z;
    if (!degenerate) {
      const glm::dvec3 a(w.positions[wt.x]);
      const glm::dvec3 cross =
          glm::cross(glm::dvec3(w.positions[wt.y]) - a, glm::dvec3(w.positions[wt.z]) - a);
      degenerate = cross == glm::dvec3(0.0);
    }
    if (degenerate) {
      ++out.dropped_degenerate;
      continue;
    }
    w.triangles.push_back(wt);
  }
  return w;
}

// Edges used an odd number of times, as sorted unique keys. Parity is per edge, and an edge
// belongs to exactly one component (both ends are in it), so these are every group's boundary.
std::vector<uint64_t> OddEdges(const std::vector<glm::uvec3>& triangles) {
  std::vector<uint64_t> edges;
  edges.reserve(triangles.size() * 3);
  for (const glm::uvec3& t : triangles) {
    edges.push_back(EdgeKey(t.x, t.y));
    edges.push_back(EdgeKey(t.y, t.z));
    edges.push_back(EdgeKey(t.z, t.x));
  }
  std::sort(edges.begin(), edges.end());
  std::vector<uint64_t> odd;
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    if ((j - i) & 1) odd.push_back(edges[i]);
    i = j;
  }
  return odd;
}

double PointSegmentDistance(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b) {
  const glm::dvec3 ab = b - a;
  const double len2 = glm::dot(ab, ab);
  const double t = len2 > 0.0 ? std::clamp(glm::dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
  return glm::length(p - (a + t * ab));
}

// Uniform hash of boundary segments: each segment is listed in every cell its
// tolerance-dilated extent touches, so a query is one cell lookup.
class SegmentHash {
 public:
  SegmentHash(const std::vector<std::pair<glm::dvec3, glm::dvec3>>& segments, double tolerance) {
    Box3 box;
    double total_length = 0.0;
    for (const auto& [a, b] : segments) {
      box.Extend(a);
      box.Extend(b);
      total_length += glm::length(b - a);
    }
    origin_ = box.min - glm::dvec3(tolerance);
    const double extent = std::max({box.Size().x, box.Size().y, box.Size().z}) + 2 * tolerance;
    // Cells about a mean edge long keep both the per-edge cell count and the per-cell edge
    // count small; at least twice the tolerance (a dilated piece then spans at most 3 cells
    // per axis) and never so small that a coordinate overflows the 21-bit key.
    const double mean = segments.empty() ? 0.0 : total_length / segments.size();
    cell_ = std::max({tolerance * 2.0, mean, extent / double(1 << 20)});
    if (!(cell_ > 0.0)) cell_ = 1.0;

    std::vector<std::pair<uint64_t, uint32_t>> entries;
    for (uint32_t s = 0; s < segments.size(); ++s) {
      const auto& [a, b] = segments[s];
      // Long segments are cut into pieces no longer than a cell so that a diagonal one does
      // not claim the whole cube of cells around it.
      const int pieces = std::max(1, int(std::ceil(glm::length(b - a) / cell_)));
      for (int k = 0; k < pieces; ++k) {
        const glm::dvec3 p0 = a + (b - a) * (double(k) / pieces);
        const glm::dvec3 p1 = a + (b - a) * (double(k + 1) / pieces);
        const glm::ivec3 lo = CellOf(glm::min(p0, p1) - tolerance);
        const glm::ivec3 hi = CellOf(glm::max(p0, p1) + tolerance);
        for (int x = lo.x; x <= hi.x; ++x)
          for (int y = lo.y; y <= hi.y; ++y)
            for (int z = lo.z; z <= hi.z; ++z) entries.emplace_back(Key({x, y, z}), s);
      }
    }
    std::sort(entries.begin(), entries.end());
    entries.erase(std::unique(entries.begin(), entries.end()), entries.end());
    segment_ids_.reserve(entries.size());
    for (size_t i = 0; i < entries.size(); ++i) {
      auto it = cells_.try_emplace(entries[i].first, uint32_t(i), uint32_t(i)).first;
      it->second.second = uint32_t(i + 1);
      segment_ids_.push_back(entries[i].second);
    }
  }

  // Segments whose dilated extent may contain p (a superset of those within tolerance).
  template <typename Fn>
  void ForCandidates(const glm::dvec3& p, Fn&& fn) const {
    auto it = cells_.find(Key(CellOf(p)));
    if (it == cells_.end()) return;
    for (uint32_t i = it->second.first; i < it->second.second; ++i) fn(segment_ids_[i]);
  }

 private:
  static constexpr double kMaxCell = double((1 << 21) - 1);

  // Everything hashed or queried lies inside the dilated box, so the clamp only guards the key.
  glm::ivec3 CellOf(const glm::dvec3& p) const {
    return glm::ivec3(glm::clamp(glm::floor((p - origin_) / cell_), glm::dvec3(0.0),
                                 glm::dvec3(kMaxCell)));
  }
  static uint64_t Key(const glm::ivec3& c) {
    return uint64_t(c.x) << 42 | uint64_t(c.y) << 21 | uint64_t(c.z);
  }

  glm::dvec3 origin_{0.0};
  double cell_ = 1.0;
  std::unordered_map<uint64_t, std::pair<uint32_t, uint32_t>> cells_;  // key -> entry range
  std::vector<uint32_t> segment_ids_;
};

// Joins open components whose boundaries run along each other: at least two distinct boundary
// vertices of one lie within `tolerance` of the other's boundary edges. Two, because pieces
// that merely touch at a corner share one point and are separate surfaces.
void JoinSeams(const std::vector<glm::vec3>& positions, const std::vector<uint64_t>& odd_edges,
               const std::vector<uint32_t>& vertex_component, double tolerance,
               UnionFind& components) {
  if (odd_edges.empty()) return;
  std::vector<std::pair<glm::dvec3, glm::dvec3>> segments;
  std::vector<uint32_t> segment_component;
  std::vector<uint32_t> boundary_vertices;
  segments.reserve(odd_edges.size());
  for (uint64_t e : odd_edges) {
    const uint32_t a = uint32_t(e >> 32), b = uint32_t(e);
    segments.emplace_back(glm::dvec3(positions[a]), glm::dvec3(positions[b]));
    segment_component.push_back(vertex_component[a]);
    boundary_vertices.push_back(a);
    boundary_vertices.push_back(b);
  }
  std::sort(boundary_vertices.begin(), boundary_vertices.end());
  boundary_vertices.erase(std::unique(boundary_vertices.begin(), boundary_vertices.end()),
                          boundary_vertices.end());

  const SegmentHash hash(segments, tolerance);
  // (component of the vertex, other component), once per vertex and other component.
  std::vector<uint64_t> near_pairs;
  std::vector<uint32_t> seen;
  for (uint32_t v : boundary_vertices) {
    const glm::dvec3 p(positions[v]);
    const uint32_t own = vertex_component[v];
    seen.clear();
    hash.ForCandidates(p, [&](uint32_t s) {
      const uint32_t other = segment_component[s];
      if (other == own || std::find(seen.begin(), seen.end(), other) != seen.end()) return;
      if (PointSegmentDistance(p, segments[s].first, segments[s].second) > tolerance) return;
      seen.push_back(other);
      near_pairs.push_back(uint64_t(own) << 32 | other);
    });
  }
  std::sort(near_pairs.begin(), near_pairs.end());
  for (size_t i = 0; i < near_pairs.size();) {
    size_t j = i;
    while (j < near_pairs.size() && near_pairs[j] == near_pairs[i]) ++j;
    if (j - i >= 2) components.Union(uint32_t(near_pairs[i] >> 32), uint32_t(near_pairs[i]));
    i = j;
  }
}

}  // namespace

PreparedMesh PrepareMesh(const Mesh& mesh, const PrepOptions& options) {
  PreparedMesh out;
  out.triangles_in = uint32_t(mesh.triangles.size());
  Welded w = WeldAndFilter(mesh, out);
  const size_t nv = w.positions.size();

  // Components through shared welded vertices, numbered by their first triangle in the input.
  UnionFind vertices(nv);
  for (const glm::uvec3& t : w.triangles) {
    vertices.Union(t.x, t.y);
    vertices.Union(t.x, t.z);
  }
  std::vector<uint32_t> root_component(nv, kNone);
  std::vector<uint32_t> tri_component(w.triangles.size());
  uint32_t component_count = 0;
  for (size_t i = 0; i < w.triangles.size(); ++i) {
    uint32_t& c = root_component[vertices.Find(w.triangles[i].x)];
    if (c == kNone) c = component_count++;
    tri_component[i] = c;
  }
  out.components = component_count;
  std::vector<uint32_t> vertex_component(nv, kNone);
  for (uint32_t v = 0; v < nv; ++v) vertex_component[v] = root_component[vertices.Find(v)];

  const std::vector<uint64_t> odd_edges = OddEdges(w.triangles);
  std::vector<bool> component_open(component_count, false);
  for (uint64_t e : odd_edges) component_open[vertex_component[uint32_t(e >> 32)]] = true;

  // Component -> group (numbered by first triangle again, so the order stays deterministic).
  UnionFind joined(component_count);
  if (options.grouping == Grouping::kSingle) {
    for (uint32_t c = 1; c < component_count; ++c) joined.Union(0, c);
  } else if (options.grouping == Grouping::kAdaptive && options.join_tolerance > 0.0) {
    // Closed components have no odd edge, so only open ones take part.
    JoinSeams(w.positions, odd_edges, vertex_component, options.join_tolerance, joined);
  }
  std::vector<uint32_t> root_group(component_count, kNone);
  std::vector<uint32_t> tri_group(w.triangles.size());
  uint32_t group_count = 0;
  for (size_t i = 0; i < w.triangles.size(); ++i) {
    uint32_t& g = root_group[joined.Find(tri_component[i])];
    if (g == kNone) g = group_count++;
    tri_group[i] = g;
  }

  // Edge parity over a union of components is the union of their parities (no edge is shared
  // between components), so a group is closed iff none of its components has an odd edge.
  out.groups.resize(group_count);
  for (Group& g : out.groups) g.closed = true;
  for (uint32_t c = 0; c < component_count; ++c)
    if (component_open[c]) out.groups[root_group[joined.Find(c)]].closed = false;

  // Stable counting sort by group keeps each group's triangles in input order.
  for (uint32_t g : tri_group) ++out.groups[g].triangle_count;
  uint32_t first = 0;
  for (Group& g : out.groups) {
    g.first_triangle = first;
    first += g.triangle_count;
  }
  std::vector<uint32_t> cursor(group_count);
  for (uint32_t g = 0; g < group_count; ++g) cursor[g] = out.groups[g].first_triangle;
  std::vector<glm::uvec3> sorted(w.triangles.size());
  for (size_t i = 0; i < w.triangles.size(); ++i) sorted[cursor[tri_group[i]]++] = w.triangles[i];

  // Renumber vertices by first use in the sorted list: positions hold only used vertices, and
  // each group's vertices end up close together in memory.
  std::vector<uint32_t> renumber(nv, kNone);
  out.positions.reserve(nv);
  out.triangles.resize(sorted.size());
  for (uint32_t g = 0; g < group_count; ++g) {
    Group& group = out.groups[g];
    for (uint32_t i = group.first_triangle; i < group.first_triangle + group.triangle_count; ++i) {
      for (int c = 0; c < 3; ++c) {
        uint32_t& r = renumber[sorted[i][c]];
        if (r == kNone) {
          r = uint32_t(out.positions.size());
          out.positions.push_back(w.positions[sorted[i][c]]);
        }
        out.triangles[i][c] = r;
        group.bounds.Extend(glm::dvec3(out.positions[r]));
      }
    }
  }
  return out;
}

}  // namespace voxel::gpu
