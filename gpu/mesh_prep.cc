#include "gpu/mesh_prep.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <numeric>
#include <optional>
#include <utility>

#include <glm/geometric.hpp>

#include "gpu/grid_space.h"
#include "gpu/parallel_for.h"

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
    // The smaller index wins, so a root is always the smallest member of its set and does not
    // depend on the order of the unions.
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<uint32_t> parent_;
};

uint32_t Bits(float v) {
  uint32_t b;
  std::memcpy(&b, &v, sizeof(b));
  return b;
}

bool FiniteBits(uint32_t b) { return (b & 0x7F800000u) != 0x7F800000u; }

bool Finite(const glm::vec3& p) {
  return FiniteBits(Bits(p.x)) && FiniteBits(Bits(p.y)) && FiniteBits(Bits(p.z));
}

// -0.0 and 0.0 are the same point; only the bits would tell them apart.
uint32_t KeyBits(float v) {
  const uint32_t b = Bits(v);
  return b == 0x80000000u ? 0u : b;
}

uint64_t PositionHash(const glm::vec3& p) {
  uint64_t h = (uint64_t(KeyBits(p.x)) | uint64_t(KeyBits(p.y)) << 32) * 0x9E3779B97F4A7C15ull;
  h ^= uint64_t(KeyBits(p.z)) * 0xC2B2AE3D27D4EB4Full;
  h ^= h >> 31;
  h *= 0xD6E8FEB86659FD93ull;
  return h ^ (h >> 32);
}

// Table sizes: a power of two at least twice `n` (load factor at most 1/2), at least 16.
int TableBits(size_t n) { return std::max(4, int(std::bit_width(std::max<size_t>(n, 1) * 2 - 1))); }

// Valid, welded, non-degenerate triangles in input order, indexing `positions`. Welded indices
// are given in order of first use by a valid triangle; each keeps the first such position.
struct Welded {
  std::vector<glm::vec3> positions;
  std::vector<glm::uvec3> triangles;
};

Welded WeldAndFilter(const Mesh& mesh, PreparedMesh& out) {
  Welded w;
  const size_t n = mesh.positions.size();
  const glm::vec3* in = mesh.positions.data();
  w.positions.reserve(n);
  w.triangles.reserve(mesh.triangles.size());

  // Open addressing with linear probing on the position bits. Positions that reach the table
  // are finite, so float == is exactly "same bits, up to the sign of zero".
  const int bits = TableBits(n);
  const size_t mask = (size_t(1) << bits) - 1;
  std::vector<uint32_t> slots(mask + 1, kNone);
  // Input index -> welded index, so each input vertex is hashed once however often it is used.
  std::vector<uint32_t> remap(n, kNone);
  auto weld = [&](uint32_t i) {
    uint32_t& r = remap[i];
    if (r != kNone) return r;
    const glm::vec3 p = in[i];
    for (size_t s = PositionHash(p) >> (64 - bits);; s = (s + 1) & mask) {
      const uint32_t id = slots[s];
      if (id == kNone) {
        slots[s] = r = uint32_t(w.positions.size());
        w.positions.push_back(p);
        return r;
      }
      if (w.positions[id] == p) return r = id;
    }
  };

  for (const glm::uvec3& t : mesh.triangles) {
    if (t.x >= n || t.y >= n || t.z >= n) {
      ++out.dropped_invalid;
      continue;
    }
    glm::uvec3 wt(remap[t.x], remap[t.y], remap[t.z]);
    if (wt.x == kNone || wt.y == kNone || wt.z == kNone) {
      // Only a triangle with a corner not welded yet can be invalid: welded vertices passed
      // this test before. Corners are welded in order, as they are first used.
      if (!Finite(in[t.x]) || !Finite(in[t.y]) || !Finite(in[t.z])) {
        ++out.dropped_invalid;
        continue;
      }
      wt.x = weld(t.x);
      wt.y = weld(t.y);
      wt.z = weld(t.z);
    }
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

// Edges used an odd number of times, as sorted unique keys (smaller index in the high half).
// Parity is per edge, and an edge belongs to exactly one component (both ends are in it), so
// these are every group's boundary. Edges are bucketed by their smaller vertex (a counting
// sort); parity within a bucket needs no sorting.
std::vector<uint64_t> OddEdges(const std::vector<glm::uvec3>& triangles, size_t vertex_count) {
  std::vector<uint32_t> start(vertex_count + 1, 0);
  for (const glm::uvec3& t : triangles) {
    ++start[std::min(t.x, t.y)];
    ++start[std::min(t.y, t.z)];
    ++start[std::min(t.z, t.x)];
  }
  uint32_t sum = 0;
  for (uint32_t& s : start) s = sum += s;  // bucket ends; the scatter moves them to the starts
  std::vector<uint32_t> other(sum);
  for (const glm::uvec3& t : triangles) {
    other[--start[std::min(t.x, t.y)]] = std::max(t.x, t.y);
    other[--start[std::min(t.y, t.z)]] = std::max(t.y, t.z);
    other[--start[std::min(t.z, t.x)]] = std::max(t.z, t.x);
  }

  // Parity by toggling a flag per far vertex: one pass flips, a second reads and clears. The
  // few odd edges of a bucket are then put in order.
  std::vector<uint8_t> parity(vertex_count, 0);
  std::vector<uint64_t> odd;
  for (uint32_t v = 0; v < vertex_count; ++v) {
    const uint32_t* const first = other.data() + start[v];
    const uint32_t* const last = other.data() + start[v + 1];
    if (first == last) continue;
    if (last - first == 1) {
      odd.push_back(uint64_t(v) << 32 | *first);
      continue;
    }
    for (const uint32_t* i = first; i < last; ++i) parity[*i] ^= 1;
    const size_t bucket_first = odd.size();
    for (const uint32_t* i = first; i < last; ++i) {
      if (parity[*i]) odd.push_back(uint64_t(v) << 32 | *i);
      parity[*i] = 0;
    }
    if (odd.size() - bucket_first > 1) std::sort(odd.begin() + bucket_first, odd.end());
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
    inv_cell_ = 1.0 / cell_;

    // Each segment is listed once in each of its cells, in segment order. Cells are numbered
    // on first sight through an open-addressing table, then listed by a counting sort.
    std::vector<uint32_t> entry_cell, entry_segment, cell_last;
    const size_t expected = segments.size() * 8;
    entry_cell.reserve(expected);
    entry_segment.reserve(expected);
    bits_ = TableBits(segments.size() * 2);
    slots_.assign(size_t(1) << bits_, kNone);
    for (uint32_t s = 0; s < segments.size(); ++s) {
      const auto& [a, b] = segments[s];
      // Long segments are cut into pieces no longer than a cell so that a diagonal one does
      // not claim the whole cube of cells around it.
      const int pieces = std::max(1, int(std::ceil(glm::length(b - a) * inv_cell_)));
      for (int k = 0; k < pieces; ++k) {
        const glm::dvec3 p0 = a + (b - a) * (double(k) / pieces);
        const glm::dvec3 p1 = a + (b - a) * (double(k + 1) / pieces);
        const glm::ivec3 lo = CellOf(glm::min(p0, p1) - tolerance);
        const glm::ivec3 hi = CellOf(glm::max(p0, p1) + tolerance);
        for (int x = lo.x; x <= hi.x; ++x)
          for (int y = lo.y; y <= hi.y; ++y)
            for (int z = lo.z; z <= hi.z; ++z) {
              const uint32_t c = FindOrAddCell(Key({x, y, z}));
              if (c == cell_last.size()) cell_last.push_back(kNone);
              if (cell_last[c] == s) continue;  // pieces of one segment share cells
              cell_last[c] = s;
              entry_cell.push_back(c);
              entry_segment.push_back(s);
            }
      }
    }
    cell_begin_.assign(cell_keys_.size() + 1, 0);
    for (uint32_t c : entry_cell) ++cell_begin_[c + 1];
    for (size_t c = 0; c < cell_keys_.size(); ++c) cell_begin_[c + 1] += cell_begin_[c];
    std::vector<uint32_t> cursor(cell_begin_.begin(), cell_begin_.end() - 1);
    segment_ids_.resize(entry_cell.size());
    for (size_t i = 0; i < entry_cell.size(); ++i)
      segment_ids_[cursor[entry_cell[i]]++] = entry_segment[i];
  }

  // Segments whose dilated extent may contain p (a superset of those within tolerance).
  template <typename Fn>
  void ForCandidates(const glm::dvec3& p, Fn&& fn) const {
    const uint64_t key = Key(CellOf(p));
    for (size_t s = Slot(key);; s = (s + 1) & (slots_.size() - 1)) {
      const uint32_t c = slots_[s];
      if (c == kNone) return;
      if (cell_keys_[c] != key) continue;
      for (uint32_t i = cell_begin_[c]; i < cell_begin_[c + 1]; ++i) fn(segment_ids_[i]);
      return;
    }
  }

 private:
  uint32_t FindOrAddCell(uint64_t key) {
    size_t s = Slot(key);
    for (;; s = (s + 1) & (slots_.size() - 1)) {
      const uint32_t c = slots_[s];
      if (c == kNone) break;
      if (cell_keys_[c] == key) return c;
    }
    const uint32_t c = uint32_t(cell_keys_.size());
    cell_keys_.push_back(key);
    slots_[s] = c;
    if (cell_keys_.size() * 2 > slots_.size()) {  // keep the load at most 1/2
      bits_ += 1;
      slots_.assign(size_t(1) << bits_, kNone);
      for (uint32_t d = 0; d < cell_keys_.size(); ++d) {
        size_t t = Slot(cell_keys_[d]);
        while (slots_[t] != kNone) t = (t + 1) & (slots_.size() - 1);
        slots_[t] = d;
      }
    }
    return c;
  }

  static constexpr double kMaxCell = double((1 << 21) - 1);

  // Everything hashed or queried lies inside the dilated box, so the clamp only guards the key.
  glm::ivec3 CellOf(const glm::dvec3& p) const {
    // Any monotone map will do, as long as listing and lookup share it: a multiplication and
    // an inline floor (this runs twice per segment piece and once per query).
    const glm::dvec3 c = glm::clamp((p - origin_) * inv_cell_, glm::dvec3(0.0), glm::dvec3(kMaxCell));
    return glm::ivec3(int(FloorToInt(c.x)), int(FloorToInt(c.y)), int(FloorToInt(c.z)));
  }
  static uint64_t Key(const glm::ivec3& c) {
    return uint64_t(c.x) << 42 | uint64_t(c.y) << 21 | uint64_t(c.z);
  }
  size_t Slot(uint64_t key) const {
    uint64_t h = key * 0x9E3779B97F4A7C15ull;
    h ^= h >> 29;
    h *= 0xBF58476D1CE4E5B9ull;
    return size_t(h >> (64 - bits_));
  }

  glm::dvec3 origin_{0.0};
  double cell_ = 1.0;
  double inv_cell_ = 1.0;
  int bits_ = 4;
  std::vector<uint64_t> cell_keys_;    // distinct cells, in order of first sight
  std::vector<uint32_t> cell_begin_;   // cell -> first entry; one more at the end
  std::vector<uint32_t> slots_;        // hash slot -> cell, kNone where empty
  std::vector<uint32_t> segment_ids_;  // entries' segments, grouped by cell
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
  std::vector<uint8_t> on_boundary(positions.size(), 0);
  segments.reserve(odd_edges.size());
  segment_component.reserve(odd_edges.size());
  for (uint64_t e : odd_edges) {
    const uint32_t a = uint32_t(e >> 32), b = uint32_t(e);
    segments.emplace_back(glm::dvec3(positions[a]), glm::dvec3(positions[b]));
    segment_component.push_back(vertex_component[a]);
    on_boundary[a] = on_boundary[b] = 1;
  }
  std::vector<uint32_t> boundary_vertices;  // ascending
  for (uint32_t v = 0; v < positions.size(); ++v)
    if (on_boundary[v]) boundary_vertices.push_back(v);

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
  const size_t nt = w.triangles.size();

  // Components through shared welded vertices, numbered by their first triangle in the input;
  // the boundary edges do not depend on them, so with options.threads > 1 a second thread finds
  // those meanwhile. Each task makes its own buffers, so that no thread writes into cache lines
  // the other has just made (that costs a wait on the other core per line).
  std::optional<UnionFind> vertices;
  std::vector<uint32_t> root_component, tri_component;
  uint32_t component_count = 0;
  auto find_components = [&] {
    vertices.emplace(nv);
    for (const glm::uvec3& t : w.triangles) {
      vertices->Union(t.x, t.y);
      vertices->Union(t.x, t.z);
    }
    root_component.assign(nv, kNone);
    tri_component.resize(nt);
    for (size_t i = 0; i < nt; ++i) {
      uint32_t& c = root_component[vertices->Find(w.triangles[i].x)];
      if (c == kNone) c = component_count++;
      tri_component[i] = c;
    }
  };
  std::vector<uint64_t> odd_edges;
  // Two tasks, [0, 2): on one thread its one chunk holds both. A small mesh keeps to one: handing
  // a task over costs more than it saves (teapot, 992 triangles: 0.06 -> 0.24 ms; bun_zipper,
  // 69k: 3.5 -> 3.3 ms).
  constexpr size_t kTwoTaskTriangles = 32768;
  const unsigned threads = nt >= kTwoTaskTriangles ? std::min(options.threads, 2u) : 1u;
  ParallelForChunks(2, threads, 1, [&](size_t, size_t b, size_t e) {
    if (b == 0) odd_edges = OddEdges(w.triangles, nv);
    if (e == 2) find_components();
  });
  out.components = component_count;
  std::vector<uint8_t> component_open(component_count, 0);
  uint32_t open_count = 0;
  for (uint64_t e : odd_edges) {
    uint8_t& open = component_open[root_component[vertices->Find(uint32_t(e >> 32))]];
    open_count += open ^ 1u;
    open = 1;
  }

  // Component -> group, numbered by first triangle again, so the order stays deterministic.
  // Without joins that numbering is the components' own.
  std::vector<uint32_t> component_group;  // empty: the identity
  uint32_t group_count = component_count;
  if (options.grouping == Grouping::kSingle) {
    group_count = std::min(component_count, 1u);
    component_group.assign(component_count, 0);
  } else if (options.grouping == Grouping::kAdaptive && options.join_tolerance > 0.0 &&
             open_count >= 2) {
    // Closed components have no odd edge, so only open ones take part; a join needs two.
    std::vector<uint32_t> vertex_component(nv);
    for (uint32_t v = 0; v < nv; ++v) vertex_component[v] = root_component[vertices->Find(v)];
    UnionFind joined(component_count);
    JoinSeams(w.positions, odd_edges, vertex_component, options.join_tolerance, joined);
    component_group.assign(component_count, kNone);
    std::vector<uint32_t> root_group(component_count, kNone);
    group_count = 0;
    // Components are numbered by first triangle, so numbering roots in component order
    // numbers groups by their first triangle.
    for (uint32_t c = 0; c < component_count; ++c) {
      uint32_t& g = root_group[joined.Find(c)];
      if (g == kNone) g = group_count++;
      component_group[c] = g;
    }
    if (group_count == component_count) component_group.clear();  // nothing was joined
  }
  auto group_of = [&](uint32_t c) { return component_group.empty() ? c : component_group[c]; };

  // Edge parity over a union of components is the union of their parities (no edge is shared
  // between components), so a group is closed iff none of its components has an odd edge.
  out.groups.resize(group_count);
  for (Group& g : out.groups) g.closed = true;
  for (uint32_t c = 0; c < component_count; ++c)
    if (component_open[c]) out.groups[group_of(c)].closed = false;

  // Stable counting sort by group keeps each group's triangles in input order.
  if (group_count <= 1) {
    if (group_count == 1) out.groups[0].triangle_count = uint32_t(nt);
    out.triangles = std::move(w.triangles);
  } else {
    for (uint32_t c : tri_component) ++out.groups[group_of(c)].triangle_count;
    std::vector<uint32_t> cursor(group_count);
    uint32_t first = 0;
    for (uint32_t g = 0; g < group_count; ++g) {
      out.groups[g].first_triangle = cursor[g] = first;
      first += out.groups[g].triangle_count;
    }
    out.triangles.resize(nt);
    for (size_t i = 0; i < nt; ++i)
      out.triangles[cursor[group_of(tri_component[i])]++] = w.triangles[i];
  }

  // Renumber vertices by first use in the sorted list: positions hold only used vertices, and
  // each group's vertices end up close together in memory. A vertex belongs to exactly one
  // group (all its triangles are in its component), so a group's bounds are those of the
  // vertices it numbers. Min and max only move on a strict inequality, as in Box3::Extend,
  // so taking each vertex once in first-use order gives the same bits (signs of zero too).
  std::vector<uint32_t> renumber(nv, kNone);
  out.positions.reserve(nv);
  for (Group& group : out.groups) {
    glm::vec3 lo = w.positions[out.triangles[group.first_triangle].x], hi = lo;
    const uint32_t end = group.first_triangle + group.triangle_count;
    for (uint32_t i = group.first_triangle; i < end; ++i) {
      glm::uvec3& t = out.triangles[i];
      for (int c = 0; c < 3; ++c) {
        uint32_t& r = renumber[t[c]];
        if (r == kNone) {
          r = uint32_t(out.positions.size());
          const glm::vec3 p = w.positions[t[c]];
          out.positions.push_back(p);
          for (int k = 0; k < 3; ++k) {
            if (p[k] < lo[k]) lo[k] = p[k];
            if (hi[k] < p[k]) hi[k] = p[k];
          }
        }
        t[c] = r;
      }
    }
    group.bounds.min = glm::dvec3(lo);
    group.bounds.max = glm::dvec3(hi);
    group.bounds.empty = false;
  }
  return out;
}

}  // namespace voxel::gpu
