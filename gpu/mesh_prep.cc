#include "gpu/mesh_prep.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <memory>
#include <numeric>
#include <optional>
#include <tuple>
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
  size_t size() const { return parent_.size(); }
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

// Valid, welded, non-degenerate triangles in input order, indexing `positions`. A welded index
// is given to each distinct finite position in order of its first input vertex; each keeps the
// position of the first corner of a valid triangle there (which differs only in signs of zero).
// Positions no valid triangle uses stay in the list: the renumbering leaves them out.
struct Welded {
  std::vector<glm::vec3> positions;
  std::vector<glm::uvec3> triangles;
};

// With `kept_from`, each kept triangle's input index there.
Welded WeldAndFilter(const Mesh& mesh, PreparedMesh& out, std::vector<uint32_t>* kept_from = nullptr) {
  Welded w;
  const size_t n = mesh.positions.size();
  const glm::vec3* in = mesh.positions.data();
  w.positions.reserve(n);
  w.triangles.reserve(mesh.triangles.size());

  // The vertices first, in index order, then the triangles: welding each corner as a triangle
  // first used it ("is it welded yet?" per corner, then "is it new?") mispredicted a branch or
  // two per triangle (2CylinderEngine: 150k per job, most of the welding's time).
  // Open addressing with linear probing on the position bits. Positions that reach the table
  // are finite, so float == is exactly "same bits, up to the sign of zero".
  const int bits = TableBits(n);
  const size_t mask = (size_t(1) << bits) - 1;
  std::vector<uint32_t> slots(mask + 1, kNone);
  std::vector<uint32_t> welded(n);  // input index -> welded index; kNone: not finite
  bool signed_zeros = false;        // some position welded with one that differs in its bits
  for (size_t i = 0; i < n; ++i) {
    const glm::vec3 p = in[i];
    if (!Finite(p)) {
      welded[i] = kNone;
      continue;
    }
    for (size_t s = PositionHash(p) >> (64 - bits);; s = (s + 1) & mask) {
      const uint32_t id = slots[s];
      if (id == kNone) {
        slots[s] = welded[i] = uint32_t(w.positions.size());
        w.positions.push_back(p);
        break;
      }
      if (w.positions[id] == p) {
        welded[i] = id;
        signed_zeros |= std::memcmp(&w.positions[id], &p, sizeof(p)) != 0;
        break;
      }
    }
  }

  // A triangle's welded corners; false when an index is out of range or a corner not finite.
  auto weld = [&](const glm::uvec3& t, glm::uvec3* wt) {
    if (t.x >= n || t.y >= n || t.z >= n) return false;
    *wt = glm::uvec3(welded[t.x], welded[t.y], welded[t.z]);
    return wt->x != kNone && wt->y != kNone && wt->z != kNone;
  };
  if (kept_from != nullptr) kept_from->reserve(mesh.triangles.size());
  for (const glm::uvec3& t : mesh.triangles) {
    glm::uvec3 wt;
    if (!weld(t, &wt)) {
      ++out.dropped_invalid;
      continue;
    }
    bool degenerate = wt.x == wt.y || wt.y == wt.z || wt.x == wt.z;
    if (!degenerate) {
      // Signs of zero change no difference's value, so the kept position does not matter here.
      const glm::dvec3 a(w.positions[wt.x]);
      const glm::dvec3 cross =
          glm::cross(glm::dvec3(w.positions[wt.y]) - a, glm::dvec3(w.positions[wt.z]) - a);
      degenerate = cross == glm::dvec3(0.0);
    }
    if (degenerate) {
      ++out.dropped_degenerate;
      continue;
    }
    if (kept_from != nullptr) kept_from->push_back(uint32_t(&t - mesh.triangles.data()));
    w.triangles.push_back(wt);
  }

  if (signed_zeros) {  // rare: take each position's bits from its first corner instead
    std::vector<uint8_t> kept(w.positions.size(), 0);
    for (const glm::uvec3& t : mesh.triangles) {
      glm::uvec3 wt;
      if (!weld(t, &wt)) continue;
      for (int c = 0; c < 3; ++c)
        if (!kept[wt[c]]) {
          kept[wt[c]] = 1;
          w.positions[wt[c]] = in[t[c]];
        }
    }
  }
  return w;
}

}  // namespace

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
  // Every entry is written by the scatter: no zeroing first. With its corners in order
  // a < b < c, a triangle puts (a, b) and (a, c) into bucket a and (b, c) into bucket b (the
  // buckets counted above): two moves of a bucket's end per triangle, not three of which two hit
  // bucket a one after the other (bun_zipper 0.63 -> 0.47 ms; ordering the corners costs more
  // than it saves in the count).
  const std::unique_ptr<uint32_t[]> other(new uint32_t[sum]);
  for (const glm::uvec3& t : triangles) {
    const uint32_t lo = std::min(t.x, t.y), hi = std::max(t.x, t.y);
    const glm::uvec3 o(std::min(lo, t.z), std::max(lo, std::min(hi, t.z)), std::max(hi, t.z));
    const uint32_t at = start[o.x] -= 2;
    other[at] = o.y;
    other[at + 1] = o.z;
    other[--start[o.y]] = o.z;
  }

  // Parity by toggling a flag per far vertex: one pass flips, a second reads and clears. The
  // few odd edges of a bucket are then put in order.
  std::vector<uint8_t> parity(vertex_count, 0);
  std::vector<uint64_t> odd;
  for (uint32_t v = 0; v < vertex_count; ++v) {
    const uint32_t* const first = other.get() + start[v];
    const uint32_t* const last = other.get() + start[v + 1];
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

namespace {

double PointSegmentDistance(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b) {
  const glm::dvec3 ab = b - a;
  const double len2 = glm::dot(ab, ab);
  const double t = len2 > 0.0 ? std::clamp(glm::dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
  return glm::length(p - (a + t * ab));
}

// A boundary edge by its two welded vertices, the smaller position in (x, y, z) order first, so
// that the rounding of the distance and of the pieces does not depend on how the vertices are
// numbered. Indices rather than positions: a triangle soup makes every edge a boundary edge.
struct Segment {
  uint32_t a, b;
};

// Uniform grid of boundary segments: each segment is listed in every cell its
// tolerance-dilated extent touches, so a query is one cell. The grid is dense, with at most a
// few cells per segment (an open-addressing table of cells cost 30 ns per listing, 1.6 ms of
// 2CylinderEngine's 13k segments): cells about a mean segment long, larger where the
// segments' box would need more, or where the listings would pass kMaxListingsPerSegment (short
// segments dense beside a wide tolerance, as in a soup on a coarse grid: 14 a segment).
// The cells only narrow the candidates, so their size never changes a query's answer.
class SegmentGrid {
 public:
  static constexpr double kMaxCellsPerSegment = 8.0;
  static constexpr size_t kMaxListingsPerSegment = 8;

  SegmentGrid(const std::vector<glm::vec3>& positions, const std::vector<Segment>& segments,
              const std::vector<uint32_t>& segment_component, double tolerance) {
    Box3 box;
    double total_length = 0.0;
    for (const Segment& s : segments) {
      const glm::dvec3 a(positions[s.a]), b(positions[s.b]);
      box.Extend(a);
      box.Extend(b);
      total_length += glm::length(b - a);
    }
    origin_ = box.min - glm::dvec3(tolerance);
    const glm::dvec3 extent = box.Size() + 2.0 * tolerance;
    // At least twice the tolerance: a dilated piece then spans at most 3 cells per axis.
    const double mean = segments.empty() ? 0.0 : total_length / double(segments.size());
    cell_ = std::max(tolerance * 2.0, mean);
    if (!(cell_ > 0.0)) cell_ = 1.0;
    const double max_cells = kMaxCellsPerSegment * double(segments.size()) + 1024.0;
    auto count = [&](double cell) {
      double cells = 1.0;
      for (int k = 0; k < 3; ++k) cells *= std::floor(extent[k] / cell) + 1.0;
      return cells;
    };
    cell_ = std::max(cell_, std::cbrt(extent.x * extent.y * extent.z / max_cells));
    while (count(cell_) > max_cells) cell_ *= 1.25;

    // Each segment is listed once in each of its cells, in segment order: the cells, where each
    // segment's listings end, then a counting sort by cell.
    const size_t max_listings = kMaxListingsPerSegment * segments.size() + 1024;
    std::vector<uint32_t> listing_cell, listing_end(segments.size());
    listing_cell.reserve(max_listings);
    while (!List(positions, segments, tolerance, extent, max_listings, &listing_cell, &listing_end))
      cell_ *= 1.5;
    const size_t cells = size_t(dims_.x) * dims_.y * dims_.z;
    cell_begin_.assign(cells + 1, 0);
    for (uint32_t c : listing_cell) ++cell_begin_[c + 1];
    for (size_t c = 0; c < cells; ++c) cell_begin_[c + 1] += cell_begin_[c];
    // cell_begin_[c] walks from c's start to its end, which is c + 1's start; then shift back.
    segment_ids_.resize(listing_cell.size());
    listing_component_.resize(listing_cell.size());
    for (uint32_t s = 0, i = 0; s < segments.size(); ++s)
      for (; i < listing_end[s]; ++i) {
        const uint32_t at = cell_begin_[listing_cell[i]]++;
        segment_ids_[at] = s;
        listing_component_[at] = segment_component[s];
      }
    for (size_t c = cells; c > 0; --c) cell_begin_[c] = cell_begin_[c - 1];
    cell_begin_[0] = 0;
    peak_bytes_ = std::max(peak_bytes_, (listing_cell.capacity() + listing_end.capacity() +
                                         cell_begin_.capacity() + segment_ids_.capacity() +
                                         listing_component_.capacity()) *
                                            sizeof(uint32_t));
  }

  // fn(segment, its component) for the segments of components other than `own` whose dilated
  // extent may contain p (a superset of those within tolerance). Most listings in a boundary
  // vertex's cell are its own boundary's: their components sit beside the ids, so that skipping
  // them reads no segment.
  template <typename Fn>
  void ForCandidates(const glm::dvec3& p, uint32_t own, Fn&& fn) const {
    const uint32_t c = Index(CellOf(p));
    for (uint32_t i = cell_begin_[c]; i < cell_begin_[c + 1]; ++i)
      if (listing_component_[i] != own) fn(segment_ids_[i], listing_component_[i]);
  }

  // The most bytes the grid held at once (its build), about.
  size_t peak_bytes() const { return peak_bytes_; }

 private:
  // Lists the segments in cells of cell_ (setting dims_); false when that would pass
  // max_listings.
  bool List(const std::vector<glm::vec3>& positions, const std::vector<Segment>& segments,
            double tolerance, const glm::dvec3& extent, size_t max_listings,
            std::vector<uint32_t>* listing_cell, std::vector<uint32_t>* listing_end) {
    inv_cell_ = 1.0 / cell_;
    for (int k = 0; k < 3; ++k) dims_[k] = uint32_t(std::floor(extent[k] * inv_cell_)) + 1;
    listing_cell->clear();
    for (uint32_t s = 0; s < segments.size(); ++s) {
      const glm::dvec3 a(positions[segments[s].a]), b(positions[segments[s].b]);
      // Long segments are cut into pieces no longer than a cell so that a diagonal one does
      // not claim the whole cube of cells around it.
      const int pieces = int(std::max<int64_t>(1, CeilToInt(glm::length(b - a) * inv_cell_)));
      // Pieces of one segment share cells. Their boxes' bounds move one way along each axis
      // (rounding keeps the order), so a cell in an earlier piece's box is in the previous one's:
      // skipping those lists each cell once without a stamp per cell (an array the size of the
      // grid). Listing a cell twice would only repeat candidates, not change a join.
      glm::uvec3 before_lo(1), before_hi(0);  // the previous piece's cells; none at first
      for (int k = 0; k < pieces; ++k) {
        // Most segments are one piece: no division there (the fractions are exact at the ends).
        const double t0 = k == 0 ? 0.0 : double(k) / pieces;
        const double t1 = k + 1 == pieces ? 1.0 : double(k + 1) / pieces;
        const glm::dvec3 p0 = a + (b - a) * t0;
        const glm::dvec3 p1 = a + (b - a) * t1;
        const glm::uvec3 lo = CellOf(glm::min(p0, p1) - tolerance);
        const glm::uvec3 hi = CellOf(glm::max(p0, p1) + tolerance);
        for (uint32_t x = lo.x; x <= hi.x; ++x)
          for (uint32_t y = lo.y; y <= hi.y; ++y)
            for (uint32_t z = lo.z; z <= hi.z; ++z) {
              if (x >= before_lo.x && x <= before_hi.x && y >= before_lo.y && y <= before_hi.y &&
                  z >= before_lo.z && z <= before_hi.z)
                continue;
              if (listing_cell->size() == max_listings) return false;  // within the reserve
              listing_cell->push_back(Index({x, y, z}));
            }
        before_lo = lo;
        before_hi = hi;
      }
      (*listing_end)[s] = uint32_t(listing_cell->size());
    }
    peak_bytes_ = std::max(peak_bytes_, (listing_cell->capacity() + listing_end->capacity()) *
                                            sizeof(uint32_t));
    return true;
  }

  // Everything listed or queried lies inside the dilated box, so the clamp only guards the
  // index against rounding. Any monotone map will do, as long as listing and lookup share it.
  glm::uvec3 CellOf(const glm::dvec3& p) const {
    glm::uvec3 c;
    for (int k = 0; k < 3; ++k)
      c[k] = uint32_t(std::clamp<int64_t>(FloorToInt((p[k] - origin_[k]) * inv_cell_), 0,
                                          int64_t(dims_[k]) - 1));
    return c;
  }
  uint32_t Index(const glm::uvec3& c) const { return (c.x * dims_.y + c.y) * dims_.z + c.z; }

  glm::dvec3 origin_{0.0};
  double cell_ = 1.0;
  double inv_cell_ = 1.0;
  glm::uvec3 dims_{1};
  std::vector<uint32_t> cell_begin_;   // cell -> first entry; one more at the end
  std::vector<uint32_t> segment_ids_;  // entries' segments, grouped by cell
  std::vector<uint32_t> listing_component_;  // and their components
  size_t peak_bytes_ = 0;
};

// Pairs (component of a boundary vertex, other component whose boundary it lies near), each
// from a distinct vertex of one share of the boundary vertices; joins in `joined` the pairs seen
// twice or more. Pairs seen once are kept until the end, and the list is compacted when it has
// doubled: a crowd of open pieces in one place then costs its distinct pairs, not one entry per
// vertex and neighbor.
class NearPairs {
 public:
  explicit NearPairs(UnionFind& joined) : joined_(joined) {}
  void Add(uint32_t own, uint32_t other) {
    pairs_.push_back(uint64_t(own) << 32 | other);
    if (pairs_.size() >= 2 * std::max<size_t>(compacted_, 1 << 16)) Compact();
  }
  void Compact() {
    peak_bytes_ = std::max(peak_bytes_, pairs_.capacity() * sizeof(uint64_t));
    std::sort(pairs_.begin(), pairs_.end());
    size_t kept = 0;
    for (size_t i = 0; i < pairs_.size();) {
      size_t j = i;
      while (j < pairs_.size() && pairs_[j] == pairs_[i]) ++j;
      if (j - i >= 2) joined_.Union(uint32_t(pairs_[i] >> 32), uint32_t(pairs_[i]));
      else pairs_[kept++] = pairs_[i];
      i = j;
    }
    pairs_.resize(kept);
    compacted_ = kept;
  }
  // After Compact: the pairs seen once, ascending.
  const std::vector<uint64_t>& singles() const { return pairs_; }
  // The most bytes the list held.
  size_t peak_bytes() const { return peak_bytes_; }

 private:
  UnionFind& joined_;
  std::vector<uint64_t> pairs_;
  size_t compacted_ = 0;
  size_t peak_bytes_ = 0;
};

// Joins open components whose boundaries run along each other: at least two distinct boundary
// vertices of one lie within `tolerance` of the other's boundary edges. Two, because pieces
// that merely touch at a corner share one point and are separate surfaces. The boundary
// vertices are shared among up to two of `threads` threads, each with its own pairs; the joins
// do not depend on how. Returns the most bytes it held at once, about (PreparedMesh::seam_bytes).
// Sets *stopped, and joins nothing more, when `stop` (may be null) says so.
size_t JoinSeams(const std::vector<glm::vec3>& positions, const std::vector<uint64_t>& odd_edges,
                 const std::vector<uint32_t>& vertex_component, double tolerance,
                 const std::function<bool()>& stop, unsigned threads, UnionFind& components,
                 bool* stopped) {
  if (odd_edges.empty()) return 0;
  std::vector<Segment> segments;
  std::vector<uint32_t> segment_component;
  std::vector<uint8_t> on_boundary(positions.size(), 0);
  segments.reserve(odd_edges.size());
  segment_component.reserve(odd_edges.size());
  for (uint64_t e : odd_edges) {
    Segment s{uint32_t(e >> 32), uint32_t(e)};
    const glm::vec3 &pa = positions[s.a], &pb = positions[s.b];
    if (std::tie(pb.x, pb.y, pb.z) < std::tie(pa.x, pa.y, pa.z)) std::swap(s.a, s.b);
    segments.push_back(s);
    segment_component.push_back(vertex_component[s.a]);
    on_boundary[s.a] = on_boundary[s.b] = 1;
  }
  std::vector<uint32_t> boundary_vertices;  // ascending
  boundary_vertices.reserve(size_t(std::count(on_boundary.begin(), on_boundary.end(), 1)));
  for (uint32_t v = 0; v < positions.size(); ++v)
    if (on_boundary[v]) boundary_vertices.push_back(v);
  const size_t held = segments.capacity() * sizeof(Segment) +
                      segment_component.capacity() * sizeof(uint32_t) + on_boundary.capacity() +
                      boundary_vertices.capacity() * sizeof(uint32_t);

  const SegmentGrid grid(positions, segments, segment_component, tolerance);
  // A share costs a handover to another thread (tens of us here): small boundaries keep to one.
  // Two at most: each holds its own pairs and stamps, which the memory estimate counts twice.
  constexpr size_t kVerticesPerShare = 2048;
  constexpr unsigned kMaxShares = 2;
  const unsigned shares = unsigned(std::clamp<size_t>(boundary_vertices.size() / kVerticesPerShare,
                                                      1, std::clamp(threads, 1u, kMaxShares)));
  // Two shares join into union-finds of their own (a union-find is not for two threads), merged
  // at the end; one joins into `components` directly.
  std::vector<UnionFind> share_joins;
  if (shares > 1) share_joins.assign(shares, UnionFind(components.size()));
  struct Share {
    explicit Share(UnionFind& joined) : pairs(joined) {}
    NearPairs pairs;
    // The last boundary vertex each component was paired with: a vertex among many open
    // pieces has as many candidates, and a list of those seen made that quadratic.
    std::vector<uint32_t> paired_with;
    bool stopped = false;
  };
  std::vector<Share> share;
  share.reserve(shares);
  for (unsigned k = 0; k < shares; ++k)
    share.emplace_back(shares > 1 ? share_joins[k] : components);
  // Shares take turns by blocks: the crowded places of a boundary lie anywhere in vertex order
  // (2CylinderEngine's first half took a fifth of the time).
  constexpr size_t kBlock = 256;
  const size_t blocks = (boundary_vertices.size() + kBlock - 1) / kBlock;
  ParallelForChunks(shares, shares, 1, [&](size_t chunk, size_t, size_t) {
    Share& mine = share[chunk];
    mine.paired_with.assign(components.size(), kNone);
    for (size_t block = chunk; block < blocks; block += shares) {
      if (stop && block % 16 == chunk && stop()) {
        mine.stopped = true;
        return;
      }
      const size_t end = std::min(boundary_vertices.size(), (block + 1) * kBlock);
      for (size_t i = block * kBlock; i < end; ++i) {
        const uint32_t v = boundary_vertices[i];
        const glm::dvec3 p(positions[v]);
        grid.ForCandidates(p, vertex_component[v], [&](uint32_t s, uint32_t other) {
          if (mine.paired_with[other] == v) return;
          // Most candidates lie farther off than the tolerance in some coordinate.
          const glm::dvec3 a(positions[segments[s].a]), b(positions[segments[s].b]);
          for (int k = 0; k < 3; ++k)
            if (p[k] < std::min(a[k], b[k]) - tolerance || p[k] > std::max(a[k], b[k]) + tolerance)
              return;
          if (PointSegmentDistance(p, a, b) > tolerance) return;
          mine.paired_with[other] = v;
          mine.pairs.Add(vertex_component[v], other);
        });
      }
    }
    mine.pairs.Compact();
  });

  // Pairs seen twice within a share joined there; so do pairs seen once in each of two shares
  // (their vertices differ: the shares do not overlap). A union-find's sets do not depend on
  // the order of the unions, so neither do the joins.
  size_t pair_bytes = 0, singles = 0;
  for (Share& mine : share) {
    if (mine.stopped) {
      *stopped = true;
      return 0;
    }
    pair_bytes += mine.pairs.peak_bytes() + mine.paired_with.capacity() * sizeof(uint32_t);
    singles += mine.pairs.singles().size();
  }
  for (UnionFind& joins : share_joins) {
    pair_bytes += joins.size() * sizeof(uint32_t);
    for (uint32_t c = 0; c < joins.size(); ++c)
      if (const uint32_t root = joins.Find(c); root != c) components.Union(c, root);
  }
  if (shares > 1) {
    std::vector<uint64_t> all;
    all.reserve(singles);
    for (const Share& mine : share)
      all.insert(all.end(), mine.pairs.singles().begin(), mine.pairs.singles().end());
    std::sort(all.begin(), all.end());
    for (size_t i = 1; i < all.size(); ++i)
      if (all[i] == all[i - 1]) components.Union(uint32_t(all[i] >> 32), uint32_t(all[i]));
    pair_bytes += all.capacity() * sizeof(uint64_t);
  }
  return held + grid.peak_bytes() + pair_bytes;
}

}  // namespace

uint64_t CountBoundaryEdges(const Mesh& mesh) {
  PreparedMesh counts;
  const Welded w = WeldAndFilter(mesh, counts);
  return OddEdges(w.triangles, w.positions.size()).size();
}

PreparedMesh PrepareMesh(const Mesh& mesh, const PrepOptions& options) {
  PreparedMesh out;
  out.triangles_in = uint32_t(mesh.triangles.size());
  auto stopping = [&] {
    out.stopped = out.stopped || (options.stop && options.stop());
    return out.stopped;
  };
  if (stopping()) return out;
  std::vector<uint32_t> kept_from;
  Welded w = WeldAndFilter(mesh, out, options.source_groups ? &kept_from : nullptr);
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
  if (stopping()) return out;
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
    out.seam_bytes = JoinSeams(w.positions, odd_edges, vertex_component, options.join_tolerance,
                               options.stop, options.threads, joined, &out.stopped);
    if (out.stopped) return out;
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

  if (options.source_groups) {
    out.source_group.assign(mesh.triangles.size(), PreparedMesh::kDropped);
    for (size_t i = 0; i < nt; ++i) out.source_group[kept_from[i]] = group_of(tri_component[i]);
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
