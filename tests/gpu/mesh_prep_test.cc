#include "gpu/mesh_prep.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <unordered_map>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "tests/support/shapes.h"

namespace voxel::gpu {
namespace {

// PrepareMesh as it was before it was tuned for speed (std::unordered_map welding, sorted
// edge keys, a hash map of cells), kept verbatim as the definition of its output: the tuned
// one must give exactly the same result for every input.
namespace reference {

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
    glm::dvec3 pa(positions[a]), pb(positions[b]);
    // From the smaller end in (x, y, z) order, so that the rounding of the distance and of the
    // pieces does not depend on how the vertices are numbered.
    if (std::tie(pb.x, pb.y, pb.z) < std::tie(pa.x, pa.y, pa.z)) std::swap(pa, pb);
    segments.emplace_back(pa, pb);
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

PreparedMesh ReferencePrepareMesh(const Mesh& mesh, const PrepOptions& options) {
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

}  // namespace reference

PreparedMesh Prep(const Mesh& m, Grouping grouping, double tolerance = 0.0) {
  PrepOptions o;
  o.grouping = grouping;
  o.join_tolerance = tolerance;
  return PrepareMesh(m, o);
}

Mesh Concat(std::initializer_list<Mesh> parts) {
  Mesh m;
  for (const Mesh& p : parts) AppendMesh(m, p);
  return m;
}

// Output invariants every call must meet.
void ExpectWellFormed(const PreparedMesh& p) {
  uint32_t next = 0;
  for (const Group& g : p.groups) {
    EXPECT_EQ(g.first_triangle, next);
    EXPECT_GT(g.triangle_count, 0u);
    next += g.triangle_count;
    for (uint32_t i = g.first_triangle; i < g.first_triangle + g.triangle_count; ++i)
      for (int c = 0; c < 3; ++c) {
        ASSERT_LT(p.triangles[i][c], p.positions.size());
        const glm::dvec3 v(p.positions[p.triangles[i][c]]);
        EXPECT_TRUE(glm::all(glm::greaterThanEqual(v, g.bounds.min)));
        EXPECT_TRUE(glm::all(glm::lessThanEqual(v, g.bounds.max)));
      }
  }
  EXPECT_EQ(next, p.triangles.size());
  EXPECT_EQ(p.triangles.size() + p.dropped_degenerate + p.dropped_invalid, p.triangles_in);
}

double SignedVolume(const PreparedMesh& p, const Group& g) {
  double v = 0.0;
  for (uint32_t i = g.first_triangle; i < g.first_triangle + g.triangle_count; ++i) {
    const glm::uvec3 t = p.triangles[i];
    v += glm::dot(glm::dvec3(p.positions[t.x]),
                  glm::cross(glm::dvec3(p.positions[t.y]), glm::dvec3(p.positions[t.z])));
  }
  return v / 6.0;
}

TEST(MeshPrepTest, WeldingMergesSplitSeamsIntoOneClosedGroup) {
  const Mesh soup = Unweld(MakeBox({0, 0, 0}, {1, 2, 3}));
  ASSERT_EQ(soup.positions.size(), 36u);
  for (Grouping grouping : {Grouping::kComponents, Grouping::kAdaptive, Grouping::kSingle}) {
    const PreparedMesh p = Prep(soup, grouping, 0.01);
    ExpectWellFormed(p);
    EXPECT_EQ(p.positions.size(), 8u);
    EXPECT_EQ(p.triangles.size(), 12u);
    EXPECT_EQ(p.components, 1u);
    ASSERT_EQ(p.groups.size(), 1u);
    EXPECT_TRUE(p.groups[0].closed);
    EXPECT_EQ(p.groups[0].bounds.min, glm::dvec3(0, 0, 0));
    EXPECT_EQ(p.groups[0].bounds.max, glm::dvec3(1, 2, 3));
  }
}

TEST(MeshPrepTest, NegativeZeroWeldsWithPositiveZero) {
  Mesh m = Unweld(MakeBox({-1, -1, -1}, {0, 0, 0}));
  // Flip the sign of every zero on half of the triangles: still the same points.
  for (size_t i = 0; i < m.positions.size() / 2; ++i)
    for (int c = 0; c < 3; ++c)
      if (m.positions[i][c] == 0.0f) m.positions[i][c] = -0.0f;
  const PreparedMesh p = Prep(m, Grouping::kComponents);
  EXPECT_EQ(p.positions.size(), 8u);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_TRUE(p.groups[0].closed);
}

TEST(MeshPrepTest, DegenerateTrianglesAreDroppedAndCounted) {
  Mesh m = MakeBox({0, 0, 0}, {1, 1, 1});
  const uint32_t n = uint32_t(m.positions.size());
  m.positions.push_back(m.positions[0]);          // n: same position as vertex 0
  m.positions.push_back({0.5f, 0.5f, 0.5f});      // n + 1
  m.positions.push_back({1.0f, 1.0f, 1.0f});      // n + 2: collinear with 0 and n + 1
  m.triangles.push_back({0, 0, 1});               // repeated index
  m.triangles.push_back({0, n, 1});               // repeated once welded
  m.triangles.push_back({0, n + 1, n + 2});       // zero area
  const PreparedMesh p = Prep(m, Grouping::kComponents);
  ExpectWellFormed(p);
  EXPECT_EQ(p.triangles_in, 15u);
  EXPECT_EQ(p.dropped_degenerate, 3u);
  EXPECT_EQ(p.dropped_invalid, 0u);
  EXPECT_EQ(p.triangles.size(), 12u);
  EXPECT_EQ(p.positions.size(), 8u);  // vertices only degenerate triangles used are gone
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_TRUE(p.groups[0].closed);
}

TEST(MeshPrepTest, TinyButNonZeroAreaTriangleIsKept) {
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0.5f, 1e-30f, 0}};
  m.triangles = {{0, 1, 2}};
  const PreparedMesh p = Prep(m, Grouping::kComponents);
  EXPECT_EQ(p.dropped_degenerate, 0u);
  EXPECT_EQ(p.triangles.size(), 1u);
}

TEST(MeshPrepTest, OutOfRangeIndicesAndNonFinitePositionsAreDropped) {
  Mesh m = MakeBox({0, 0, 0}, {1, 1, 1});
  const uint32_t n = uint32_t(m.positions.size());
  m.positions.push_back({std::numeric_limits<float>::quiet_NaN(), 0, 0});
  m.positions.push_back({0, std::numeric_limits<float>::infinity(), 0});
  m.triangles.push_back({0, 1, n + 2});     // out of range
  m.triangles.push_back({0, 1, 0xFFFFFFFFu});
  m.triangles.push_back({0, n, 1});         // NaN
  m.triangles.push_back({n + 1, 0, 1});     // infinity
  const PreparedMesh p = Prep(m, Grouping::kAdaptive, 0.1);
  ExpectWellFormed(p);
  EXPECT_EQ(p.triangles_in, 16u);
  EXPECT_EQ(p.dropped_invalid, 4u);
  EXPECT_EQ(p.dropped_degenerate, 0u);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_TRUE(p.groups[0].closed);
  for (const glm::vec3& v : p.positions) EXPECT_TRUE(std::isfinite(v.x + v.y + v.z));
}

TEST(MeshPrepTest, EmptyMeshGivesNoGroups) {
  const PreparedMesh p = Prep(Mesh{}, Grouping::kAdaptive, 1.0);
  EXPECT_EQ(p.triangles_in, 0u);
  EXPECT_EQ(p.components, 0u);
  EXPECT_TRUE(p.groups.empty());
  EXPECT_TRUE(p.positions.empty());
}

TEST(MeshPrepTest, TwoDisjointSpheresGiveTwoClosedGroups) {
  const Mesh m = Concat({MakeUvSphere({0, 0, 0}, 1, 16, 8), MakeUvSphere({3, 0, 0}, 1, 16, 8)});
  const PreparedMesh p = Prep(m, Grouping::kAdaptive, 0.05);
  ExpectWellFormed(p);
  EXPECT_EQ(p.components, 2u);
  ASSERT_EQ(p.groups.size(), 2u);
  EXPECT_TRUE(p.groups[0].closed);
  EXPECT_TRUE(p.groups[1].closed);
  EXPECT_NEAR(p.groups[0].bounds.max.x, 1.0, 1e-6);
  EXPECT_NEAR(p.groups[1].bounds.min.x, 2.0, 1e-6);
}

TEST(MeshPrepTest, InterpenetratingClosedBoxesAreNeverJoined) {
  const Mesh m = Concat({MakeBox({0, 0, 0}, {2, 2, 2}), MakeBox({1, 1, 1}, {3, 3, 3})});
  const PreparedMesh p = Prep(m, Grouping::kAdaptive, 0.5);
  ExpectWellFormed(p);
  EXPECT_EQ(p.components, 2u);
  ASSERT_EQ(p.groups.size(), 2u);
  EXPECT_TRUE(p.groups[0].closed && p.groups[1].closed);
}

TEST(MeshPrepTest, BoxWithMissingFaceIsOpen) {
  const PreparedMesh p =
      Prep(MakeBoxWithoutFace({0, 0, 0}, {1, 1, 1}, BoxFace::kMinY), Grouping::kComponents);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_FALSE(p.groups[0].closed);
}

TEST(MeshPrepTest, ClosednessIsEdgeParityNotManifoldness) {
  // A triangle and its mirror image: every edge used twice, so parity cancels everywhere.
  Mesh two_sided;
  two_sided.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  two_sided.triangles = {{0, 1, 2}, {0, 2, 1}};
  PreparedMesh p = Prep(two_sided, Grouping::kComponents);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_TRUE(p.groups[0].closed);

  // A box with an extra fin on one edge: that edge is used three times.
  Mesh fin = MakeBox({0, 0, 0}, {1, 1, 1});
  fin.positions.push_back({0.5f, -1.0f, -1.0f});
  fin.triangles.push_back({0, 1, uint32_t(fin.positions.size() - 1)});
  p = Prep(fin, Grouping::kComponents);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_FALSE(p.groups[0].closed);
}

// A closed box cut at z = 0.5 into two trays; the upper one lifted by `gap`. Each tray is open,
// their rims run along each other.
Mesh SplitBox(double gap) {
  return Concat({MakeBoxWithoutFace({0, 0, 0}, {1, 1, 0.5}, BoxFace::kMaxZ),
                 MakeBoxWithoutFace({0, 0, 0.5 + gap}, {1, 1, 1}, BoxFace::kMinZ)});
}

TEST(MeshPrepTest, AdaptiveJoinsOpenHalvesWhoseSeamIsWithinTolerance) {
  const PreparedMesh p = Prep(SplitBox(1e-4), Grouping::kAdaptive, 1e-3);
  ExpectWellFormed(p);
  EXPECT_EQ(p.components, 2u);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_EQ(p.groups[0].triangle_count, 20u);
  // The seam's edges are not shared, so by edge parity the joined group is still open.
  EXPECT_FALSE(p.groups[0].closed);
  EXPECT_EQ(p.groups[0].bounds.min, glm::dvec3(0, 0, 0));
  EXPECT_EQ(p.groups[0].bounds.max, glm::dvec3(1, 1, 1));
}

TEST(MeshPrepTest, ComponentsGroupingKeepsOpenHalvesApart) {
  const PreparedMesh p = Prep(SplitBox(1e-4), Grouping::kComponents, 1e-3);
  EXPECT_EQ(p.components, 2u);
  ASSERT_EQ(p.groups.size(), 2u);
  EXPECT_FALSE(p.groups[0].closed);
  EXPECT_FALSE(p.groups[1].closed);
}

TEST(MeshPrepTest, AdaptiveDoesNotJoinSeamsFartherThanTolerance) {
  EXPECT_EQ(Prep(SplitBox(1e-2), Grouping::kAdaptive, 1e-3).groups.size(), 2u);
}

TEST(MeshPrepTest, ZeroToleranceMeansNoJoining) {
  EXPECT_EQ(Prep(SplitBox(1e-4), Grouping::kAdaptive, 0.0).groups.size(), 2u);
  EXPECT_EQ(Prep(SplitBox(1e-4), Grouping::kAdaptive, -1.0).groups.size(), 2u);
}

TEST(MeshPrepTest, AdaptiveJoinsSeamOffsetSideways) {
  // Upper tray shifted in x and y by 1e-4: its rim vertices lie beside the lower rim's edges.
  const Mesh m = Concat({MakeBoxWithoutFace({0, 0, 0}, {1, 1, 0.5}, BoxFace::kMaxZ),
                         MakeBoxWithoutFace({1e-4, 1e-4, 0.5}, {1 + 1e-4, 1 + 1e-4, 1},
                                            BoxFace::kMinZ)});
  EXPECT_EQ(Prep(m, Grouping::kAdaptive, 1e-3).groups.size(), 1u);
}

// Open boxes stacked closer than the tolerance: every rim vertex has every other rim for
// candidates, so the join's queries grow with the square of the crowd.
Mesh StackedOpenBoxes(int count) {
  Mesh boxes;
  for (int i = 0; i < count; ++i)
    AppendMesh(boxes, MakeBoxWithoutFace({0, 0, 1e-5 * i}, {1, 1, 1 + 1e-5 * i}, BoxFace::kMaxZ));
  return boxes;
}

TEST(MeshPrepTest, StopEndsThePreparationBetweenStagesAndInsideTheJoin) {
  const Mesh m = StackedOpenBoxes(1200);  // 4800 rim vertices
  PrepOptions o;
  o.join_tolerance = 1e-3;
  // Asked at once: nothing is made.
  o.stop = [] { return true; };
  PreparedMesh p = PrepareMesh(m, o);
  EXPECT_TRUE(p.stopped);
  EXPECT_TRUE(p.groups.empty());
  // Only the join's own questions say stop (the first two are the stages before it): it ends
  // part way through its boundary vertices, asked every 4096.
  int asked = 0;
  o.stop = [&asked] { return ++asked > 2; };
  p = PrepareMesh(m, o);
  EXPECT_TRUE(p.stopped);
  EXPECT_EQ(asked, 3);
  EXPECT_TRUE(p.groups.empty());
  // Never: one group, as without the question.
  o.stop = [] { return false; };
  p = PrepareMesh(m, o);
  EXPECT_FALSE(p.stopped);
  EXPECT_EQ(p.groups.size(), 1u);
  o.stop = nullptr;
  EXPECT_EQ(PrepareMesh(m, o).groups.size(), 1u);
}

TEST(MeshPrepTest, OpenPiecesTouchingAtOneVertexDoNotJoin) {
  const double e = 1e-4;
  const Mesh m = Concat({MakeBoxWithoutFace({0, 0, 0}, {1, 1, 1}, BoxFace::kMaxZ),
                         MakeBoxWithoutFace({1 + e, 1 + e, 1 + e}, {2, 2, 2}, BoxFace::kMinZ)});
  const PreparedMesh p = Prep(m, Grouping::kAdaptive, 1e-3);
  EXPECT_EQ(p.components, 2u);
  EXPECT_EQ(p.groups.size(), 2u);
}

TEST(MeshPrepTest, OpenPieceNeverJoinsClosedNeighbour) {
  // The open tray's rim lies on the closed box's top face edges.
  const Mesh m = Concat({MakeBoxWithoutFace({0, 0, 0}, {1, 1, 0.5}, BoxFace::kMaxZ),
                         MakeBox({0, 0, 0.5 + 1e-5}, {1, 1, 1})});
  const PreparedMesh p = Prep(m, Grouping::kAdaptive, 1e-3);
  ASSERT_EQ(p.groups.size(), 2u);
  EXPECT_FALSE(p.groups[0].closed);
  EXPECT_TRUE(p.groups[1].closed);
}

TEST(MeshPrepTest, SingleGroupingPutsEverythingInOneGroup) {
  const Mesh closed = Concat({MakeUvSphere({0, 0, 0}, 1, 12, 6), MakeBox({5, 5, 5}, {6, 6, 6})});
  PreparedMesh p = Prep(closed, Grouping::kSingle);
  EXPECT_EQ(p.components, 2u);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_TRUE(p.groups[0].closed);
  EXPECT_EQ(p.groups[0].bounds.max, glm::dvec3(6, 6, 6));

  const Mesh mixed = Concat({closed, MakeBoxWithoutFace({9, 9, 9}, {10, 10, 10}, BoxFace::kMaxX)});
  p = Prep(mixed, Grouping::kSingle);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_FALSE(p.groups[0].closed);
}

TEST(MeshPrepTest, GroupsAreContiguousInFirstTriangleOrderAndKeepWinding) {
  // Triangles of two boxes interleaved, the second box first.
  const Mesh a = MakeBox({10, 0, 0}, {11, 1, 1});
  const Mesh b = MakeBox({0, 0, 0}, {2, 2, 2});
  Mesh m;
  m.positions = a.positions;
  m.positions.insert(m.positions.end(), b.positions.begin(), b.positions.end());
  for (size_t i = 0; i < 12; ++i) {
    m.triangles.push_back(b.triangles[i] + 8u);
    m.triangles.push_back(a.triangles[i]);
  }
  const PreparedMesh p = Prep(m, Grouping::kAdaptive, 0.1);
  ExpectWellFormed(p);
  ASSERT_EQ(p.groups.size(), 2u);
  EXPECT_EQ(p.groups[0].bounds.max, glm::dvec3(2, 2, 2));   // b came first
  EXPECT_EQ(p.groups[1].bounds.min, glm::dvec3(10, 0, 0));
  EXPECT_NEAR(SignedVolume(p, p.groups[0]), 8.0, 1e-6);     // outward winding kept
  EXPECT_NEAR(SignedVolume(p, p.groups[1]), 1.0, 1e-6);

  // Within a group the input order is kept, with each triangle's vertices in input order.
  for (uint32_t i = 0; i < 12; ++i)
    for (int c = 0; c < 3; ++c)
      EXPECT_EQ(p.positions[p.triangles[i][c]], b.positions[b.triangles[i][c]]);
}

// Each input triangle's group, for the crossings collected while the mesh is prepared: the
// group whose triangles hold its corners' positions in its order, or kDropped.
TEST(MeshPrepTest, SourceGroupsNameEachInputTrianglesGroup) {
  Mesh m = Concat({MakeBox({10, 0, 0}, {11, 1, 1}), MakeUvSphere({0, 0, 0}, 1, 12, 6),
                   MakeBoxWithoutFace({3, 3, 3}, {4, 4, 4}, BoxFace::kMaxZ)});
  const uint32_t n = uint32_t(m.positions.size());
  m.positions.push_back({std::numeric_limits<float>::quiet_NaN(), 0, 0});
  m.triangles.insert(m.triangles.begin() + 5, {0, 0, 1});      // repeated index
  m.triangles.insert(m.triangles.begin() + 40, {0, 1, n + 7});  // out of range
  m.triangles.push_back({0, n, 1});                             // not finite
  for (const Grouping grouping : {Grouping::kAdaptive, Grouping::kComponents, Grouping::kSingle}) {
    PrepOptions o;
    o.grouping = grouping;
    o.source_groups = true;
    const PreparedMesh p = PrepareMesh(m, o);
    ExpectWellFormed(p);
    ASSERT_EQ(p.source_group.size(), m.triangles.size());
    // Kept triangles in input order, per group: the prepared groups' triangles in theirs.
    std::vector<uint32_t> next(p.groups.size(), 0);
    uint32_t dropped = 0;
    for (size_t t = 0; t < m.triangles.size(); ++t) {
      const uint32_t g = p.source_group[t];
      if (g == PreparedMesh::kDropped) {
        ++dropped;
        continue;
      }
      ASSERT_LT(g, p.groups.size());
      ASSERT_LT(next[g], p.groups[g].triangle_count);
      const glm::uvec3 kept = p.triangles[p.groups[g].first_triangle + next[g]++];
      for (int c = 0; c < 3; ++c)
        EXPECT_EQ(p.positions[kept[c]], m.positions[m.triangles[t][c]]) << t << " corner " << c;
    }
    EXPECT_EQ(dropped, p.dropped_degenerate + p.dropped_invalid);
    EXPECT_EQ(dropped, 3u);
    for (size_t g = 0; g < p.groups.size(); ++g) EXPECT_EQ(next[g], p.groups[g].triangle_count);
  }
  EXPECT_TRUE(Prep(m, Grouping::kAdaptive).source_group.empty()) << "only when asked";
}

TEST(MeshPrepTest, InconsistentOrientationIsKeptAsGiven) {
  Mesh m = MakeBox({0, 0, 0}, {1, 1, 1});
  std::swap(m.triangles[3].y, m.triangles[3].z);  // one flipped triangle
  const PreparedMesh p = Prep(m, Grouping::kComponents);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_TRUE(p.groups[0].closed);  // parity does not care about orientation
  for (int c = 0; c < 3; ++c)
    EXPECT_EQ(p.positions[p.triangles[3][c]], m.positions[m.triangles[3][c]]);
}

// A sheet of n x n tiles, each its own piece: no two neighbours (diagonal ones included) share
// a height, so nothing welds, but every seam is within 6e-5.
Mesh TiledSheet(int n) {
  Mesh m;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const float z = float((i * n + j) % 7) * 1e-5f;
      const uint32_t base = uint32_t(m.positions.size());
      m.positions.push_back({float(i), float(j), z});
      m.positions.push_back({float(i + 1), float(j), z});
      m.positions.push_back({float(i + 1), float(j + 1), z});
      m.positions.push_back({float(i), float(j + 1), z});
      m.triangles.push_back({base, base + 1, base + 2});
      m.triangles.push_back({base, base + 2, base + 3});
    }
  return m;
}

TEST(MeshPrepTest, AdaptiveJoinsManyTilesQuickly) {
  const auto start = std::chrono::steady_clock::now();
  const PreparedMesh p = Prep(TiledSheet(100), Grouping::kAdaptive, 1e-3);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(p.components, 10000u);
  ASSERT_EQ(p.groups.size(), 1u);
  EXPECT_FALSE(p.groups[0].closed);
  EXPECT_LT(seconds, 10.0);  // debug build; quadratic joining would take minutes
}

// Two open triangles A and B along one seam, each seam's two vertices far apart in vertex order
// (300 boundary vertices of separate tiles between them): with two threads the join's shares
// take turns by blocks of boundary vertices, so each share sees each pair once, and the join
// must still count the pair twice.
TEST(MeshPrepTest, SeamVerticesInDifferentSharesStillJoin) {
  Mesh m;
  auto tile = [&](float x) {
    const uint32_t base = uint32_t(m.positions.size());
    for (glm::vec3 corner :
         {glm::vec3(0, 0, 0), glm::vec3(1, 0, 0), glm::vec3(1, 1, 0), glm::vec3(0, 1, 0)})
      m.positions.push_back(corner + glm::vec3(x, 10, 0));
    m.triangles.push_back({base, base + 1, base + 2});
    m.triangles.push_back({base, base + 2, base + 3});
  };
  const float offset = 1e-4f;  // B's seam beside A's, within the tolerance
  m.positions.push_back({0, 0, 0});            // 0: A's first seam vertex
  m.positions.push_back({0, offset, offset});  // 1: B's
  for (int i = 0; i < 75; ++i) tile(2.0f * float(i));
  const uint32_t second = uint32_t(m.positions.size());
  m.positions.push_back({1, 0, 0});            // A's second seam vertex
  m.positions.push_back({1, offset, offset});  // B's
  m.positions.push_back({0.5f, 1, 0});         // A's apex
  m.positions.push_back({0.5f, -1, 0});        // B's
  m.triangles.push_back({0, second, second + 2});
  m.triangles.push_back({1, second + 3, second + 1});
  for (int i = 75; i < 1100; ++i) tile(2.0f * float(i));  // 4,400 boundary vertices in all

  PrepOptions o;
  o.grouping = Grouping::kAdaptive;
  o.join_tolerance = 1e-3;
  for (unsigned threads : {1u, 2u}) {
    o.threads = threads;
    const PreparedMesh p = PrepareMesh(m, o);
    EXPECT_EQ(p.components, 1102u) << threads;
    EXPECT_EQ(p.groups.size(), 1101u) << threads;  // A and B joined, the tiles apart
  }
}

// --- The tuned PrepareMesh against the reference ------------------------------------------

// Exact comparison: float and double bits included (a sign of zero would count).
template <typename T>
bool SameBits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

void ExpectSameAsReference(const Mesh& m, const PrepOptions& o, const std::string& what) {
  SCOPED_TRACE(what + " grouping " + std::to_string(int(o.grouping)) + " tolerance " +
               std::to_string(o.join_tolerance));
  const PreparedMesh want = reference::ReferencePrepareMesh(m, o);
  const PreparedMesh got = PrepareMesh(m, o);
  EXPECT_EQ(got.triangles_in, want.triangles_in);
  EXPECT_EQ(got.dropped_degenerate, want.dropped_degenerate);
  EXPECT_EQ(got.dropped_invalid, want.dropped_invalid);
  EXPECT_EQ(got.components, want.components);
  ASSERT_EQ(got.positions.size(), want.positions.size());
  for (size_t i = 0; i < want.positions.size(); ++i)
    ASSERT_TRUE(SameBits(got.positions[i], want.positions[i])) << "position " << i;
  ASSERT_EQ(got.triangles.size(), want.triangles.size());
  for (size_t i = 0; i < want.triangles.size(); ++i)
    ASSERT_EQ(got.triangles[i], want.triangles[i]) << "triangle " << i;
  ASSERT_EQ(got.groups.size(), want.groups.size());
  for (size_t g = 0; g < want.groups.size(); ++g) {
    const Group& a = got.groups[g];
    const Group& b = want.groups[g];
    EXPECT_EQ(a.first_triangle, b.first_triangle) << "group " << g;
    EXPECT_EQ(a.triangle_count, b.triangle_count) << "group " << g;
    EXPECT_EQ(a.closed, b.closed) << "group " << g;
    EXPECT_EQ(a.bounds.empty, b.bounds.empty) << "group " << g;
    EXPECT_TRUE(SameBits(a.bounds.min, b.bounds.min) && SameBits(a.bounds.max, b.bounds.max))
        << "group " << g;
  }
}

void ExpectSameAsReferenceForAllOptions(const Mesh& m, const std::string& what,
                                        std::initializer_list<double> tolerances) {
  for (Grouping grouping : {Grouping::kAdaptive, Grouping::kComponents, Grouping::kSingle})
    for (double tolerance : tolerances)
      for (unsigned threads : {1u, 2u}) {  // two: the join shares its boundary vertices
        PrepOptions o;
        o.grouping = grouping;
        o.join_tolerance = tolerance;
        o.threads = threads;
        ExpectSameAsReference(m, o, what + " threads " + std::to_string(threads));
      }
}

// A random soup: pieces of the procedural shapes, moved onto a coarse lattice (so that
// pieces touch, seams nearly coincide and far vertices weld), some opened, unwelded,
// shuffled; then duplicates, degenerates, signed zeros, out-of-range indices, non-finite
// positions and stray vertices.
Mesh RandomMesh(std::mt19937& rng) {
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  auto chance = [&](double p) { return std::bernoulli_distribution(p)(rng); };
  auto below = [&](uint32_t n) { return std::uniform_int_distribution<uint32_t>(0, n - 1)(rng); };
  Mesh m;
  const int pieces = 1 + int(below(6));
  for (int k = 0; k < pieces; ++k) {
    const glm::dvec3 at(std::round(uniform(-3, 3)) * 0.5, std::round(uniform(-3, 3)) * 0.5,
                        std::round(uniform(-3, 3)) * 0.5 + (chance(0.3) ? uniform(-1e-3, 1e-3) : 0.0));
    const double size = 0.5 * (1 + below(3));
    Mesh part;
    switch (below(6)) {
      case 0: part = MakeBox(at, at + size); break;
      case 1: part = MakeBoxWithoutFace(at, at + size, BoxFace(below(6))); break;
      case 2: part = MakeUvSphere(at, size, 3 + below(10), 2 + below(6)); break;
      case 3: part = MakeIcosphere(at, size, below(3)); break;
      case 4: part = MakeTorus(at, size, size * 0.3, 3 + below(10), 3 + below(6)); break;
      default: {  // a strip of quads, each its own piece with a slightly different height
        for (uint32_t i = 0; i < 2 + below(8); ++i) {
          const float z = float(at.z + 1e-4 * below(3));
          const uint32_t b = uint32_t(part.positions.size());
          part.positions.push_back({float(at.x + i), float(at.y), z});
          part.positions.push_back({float(at.x + i + 1), float(at.y), z});
          part.positions.push_back({float(at.x + i + 1), float(at.y + 1), z});
          part.positions.push_back({float(at.x + i), float(at.y + 1), z});
          part.triangles.push_back({b, b + 1, b + 2});
          part.triangles.push_back({b, b + 2, b + 3});
        }
      }
    }
    if (chance(0.3) && part.triangles.size() > 2)
      part = RemoveTriangles(part, below(uint32_t(part.triangles.size())), 1 + below(3));
    if (chance(0.4)) part = Unweld(part);
    AppendMesh(m, part);
  }
  // Stray vertices, duplicates and signed zeros.
  for (uint32_t i = below(4); i > 0; --i) m.positions.push_back({float(uniform(-9, 9)), 0.0f, 1.0f});
  const uint32_t n = uint32_t(m.positions.size());
  for (uint32_t i = below(n / 4 + 1); i > 0; --i) {
    const uint32_t v = below(n);
    m.positions.push_back(m.positions[v]);
    for (glm::uvec3& t : m.triangles)
      for (int c = 0; c < 3; ++c)
        if (t[c] == v && chance(0.5)) t[c] = uint32_t(m.positions.size() - 1);
  }
  for (glm::vec3& p : m.positions)
    for (int c = 0; c < 3; ++c)
      if (p[c] == 0.0f && chance(0.5)) p[c] = -0.0f;
  // Degenerate, invalid and non-finite triangles.
  const uint32_t np = uint32_t(m.positions.size());
  for (uint32_t i = below(5); i > 0; --i) {
    const uint32_t a = below(np), b = below(np);
    m.triangles.push_back({a, a, b});
  }
  for (uint32_t i = below(3); i > 0; --i) m.triangles.push_back({below(np), np + below(3), 0});
  if (chance(0.3)) {
    m.positions.push_back({std::numeric_limits<float>::quiet_NaN(), 0, 0});
    m.positions.push_back({0, -std::numeric_limits<float>::infinity(), 0});
    m.triangles.push_back({uint32_t(m.positions.size() - 2), 0, 1});
    m.triangles.push_back({0, uint32_t(m.positions.size() - 1), 1});
  }
  if (chance(0.3)) {  // collinear points
    const uint32_t b = uint32_t(m.positions.size());
    m.positions.push_back({0, 0, 0});
    m.positions.push_back({1, 1, 1});
    m.positions.push_back({2, 2, 2});
    m.triangles.push_back({b, b + 1, b + 2});
  }
  std::shuffle(m.triangles.begin(), m.triangles.end(), rng);
  // Renumber the input vertices at random too.
  std::vector<uint32_t> perm(m.positions.size());
  std::iota(perm.begin(), perm.end(), 0u);
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<glm::vec3> shuffled(m.positions.size());
  for (size_t i = 0; i < perm.size(); ++i) shuffled[perm[i]] = m.positions[i];
  m.positions = std::move(shuffled);
  for (glm::uvec3& t : m.triangles)
    for (int c = 0; c < 3; ++c)
      if (t[c] < perm.size()) t[c] = perm[t[c]];
  return m;
}

// Triangles with indices into a small lattice of points: heavy welding, non-manifold edges,
// repeated triangles, everything touching everything.
Mesh LatticeSoup(std::mt19937& rng) {
  Mesh m;
  const int side = 2 + int(rng() % 4);
  for (int x = 0; x < side; ++x)
    for (int y = 0; y < side; ++y)
      for (int z = 0; z < side; ++z)
        for (int copy = 0; copy < 2; ++copy) m.positions.push_back({float(x), float(y), float(z)});
  const uint32_t n = uint32_t(m.positions.size());
  const uint32_t count = 1 + rng() % 200;
  for (uint32_t i = 0; i < count; ++i) m.triangles.push_back({rng() % n, rng() % n, rng() % n});
  return m;
}

TEST(MeshPrepReferenceTest, RandomSoupsMatchTheReference) {
  std::mt19937 rng(20261213);
  // How often the interesting cases came up, so that the generator is known to reach them.
  int joined = 0, invalid = 0, degenerate = 0, open = 0, closed = 0, negative_zero = 0;
  for (int i = 0; i < 300; ++i) {
    const Mesh m = i % 3 == 2 ? LatticeSoup(rng) : RandomMesh(rng);
    ExpectSameAsReferenceForAllOptions(m, "random mesh " + std::to_string(i),
                                       {0.0, 1e-5, 2e-3, 0.1, 0.6});
    if (HasFailure()) return;
    const PreparedMesh p = Prep(m, Grouping::kAdaptive, 2e-3);
    joined += p.groups.size() < p.components;
    invalid += p.dropped_invalid > 0;
    degenerate += p.dropped_degenerate > 0;
    for (const Group& g : p.groups) (g.closed ? closed : open) += 1;
    for (const glm::vec3& v : p.positions)
      negative_zero += std::signbit(v.x) && v.x == 0.0f;
  }
  EXPECT_GT(joined, 10);
  EXPECT_GT(invalid, 10);
  EXPECT_GT(degenerate, 10);
  EXPECT_GT(open, 10);
  EXPECT_GT(closed, 10);
  EXPECT_GT(negative_zero, 10);
}

TEST(MeshPrepReferenceTest, ConstructedMeshesMatchTheReference) {
  ExpectSameAsReferenceForAllOptions(Mesh{}, "empty", {0.0, 1.0});
  ExpectSameAsReferenceForAllOptions(TiledSheet(30), "tiled sheet", {0.0, 1e-3});
  // 10,000 boundary vertices: the join takes them in two shares on two threads.
  ExpectSameAsReferenceForAllOptions(TiledSheet(50), "larger tiled sheet", {1e-3});
  ExpectSameAsReferenceForAllOptions(SplitBox(1e-4), "split box", {0.0, 1e-3, 1e-5});
  ExpectSameAsReferenceForAllOptions(Unweld(MakeTorus({0, 0, 0}, 2, 0.5, 24, 12)),
                                     "unwelded torus", {0.0, 0.1});
  ExpectSameAsReferenceForAllOptions(
      Concat({MakeIcosphere({0, 0, 0}, 1, 3), MakeBoxWithoutFace({0.5, 0, 0}, {2, 1, 1}, BoxFace::kMinX),
              MakeBoxWithoutFace({2, 0, 0}, {3, 1, 1}, BoxFace::kMaxX)}),
      "mixed", {0.0, 1e-3, 0.2});
  // Over 32,768 triangles, so that two threads find the boundary edges beside the components.
  auto sphere = [](double x) { return MakeUvSphere({x, 0, 0}, 1, 64, 32); };
  ExpectSameAsReferenceForAllOptions(
      Concat({sphere(0), sphere(3), sphere(6), sphere(9), sphere(12), sphere(15), sphere(18),
              sphere(21), sphere(24), MakeBoxWithoutFace({0, 3, 0}, {1, 4, 1}, BoxFace::kMinX)}),
      "nine spheres and an open box", {0.0, 0.2});
}

// Minimal OBJ reader (v and f lines; f with any of v, v/t, v//n, v/t/n and negative indices,
// polygons fanned): enough for the test meshes without linking the client's loader.
bool ReadObj(const std::string& path, Mesh* m) {
  std::ifstream in(path);
  if (!in) return false;
  std::string line;
  std::vector<uint32_t> face;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string tag;
    s >> tag;
    if (tag == "v") {
      glm::vec3 p;
      s >> p.x >> p.y >> p.z;
      m->positions.push_back(p);
    } else if (tag == "f") {
      face.clear();
      for (std::string corner; s >> corner;) {
        const long i = std::stol(corner.substr(0, corner.find('/')));
        face.push_back(uint32_t(i < 0 ? long(m->positions.size()) + i : i - 1));
      }
      for (size_t k = 2; k < face.size(); ++k) m->triangles.push_back({face[0], face[k - 1], face[k]});
    }
  }
  return true;
}

TEST(MeshPrepReferenceTest, RealMeshesMatchTheReference) {
  std::vector<std::string> paths;
  for (const char* name : {"bunny.obj", "car.obj", "spider.obj", "teapot.obj", "test_nm.obj"})
    paths.push_back(std::string(VOXEL_TEST_DATA) + "/" + name);
  // More meshes (e.g. the shared mesh collection): every .obj in VOXEL_PREP_MESH_DIR.
  if (const char* dir = std::getenv("VOXEL_PREP_MESH_DIR"))
    for (const auto& entry : std::filesystem::directory_iterator(dir))
      if (entry.path().extension() == ".obj") paths.push_back(entry.path().string());
  for (const std::string& path : paths) {
    Mesh m;
    ASSERT_TRUE(ReadObj(path, &m)) << path;
    const Box3 box = TriangleBounds(m);
    const double size = std::max({box.Size().x, box.Size().y, box.Size().z});
    // Joining tolerances of a quarter voxel at 64, 256 and 1024 voxels across.
    ExpectSameAsReferenceForAllOptions(m, path, {0.0, size / 256, size / 1024, size / 4096});
    if (HasFailure()) return;
  }
}

}  // namespace
}  // namespace voxel::gpu
