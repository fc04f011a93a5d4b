#include "gpu/winding/winding_refiner.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <unordered_map>

#include <glm/common.hpp>

namespace voxel::gpu {
namespace {

uint64_t EdgeKey(uint32_t a, uint32_t b) { return uint64_t(std::min(a, b)) << 32 | std::max(a, b); }

// Top-cell corners along one axis whose voxels are [begin, end) in grid coordinates: the
// multiples of `cell` from the last at or below begin to the first at or beyond end.
std::vector<uint32_t> Lattice(uint32_t begin, uint32_t end, uint32_t cell) {
  std::vector<uint32_t> out;
  for (uint32_t v = begin / cell * cell;; v += cell) {
    out.push_back(v);
    if (v >= end) break;
  }
  return out;
}

bool AnyBitIn(const uint64_t* row, uint32_t begin, uint32_t end) {
  if (begin >= end) return false;
  const uint32_t wb = begin >> 6, we = (end - 1) >> 6;
  for (uint32_t w = wb; w <= we; ++w) {
    uint64_t v = row[w];
    if (w == wb) v &= ~uint64_t(0) << (begin & 63);
    if (w == we && (end & 63) != 0) v &= (uint64_t(1) << (end & 63)) - 1;
    if (v) return true;
  }
  return false;
}

void SetBit(uint64_t* row, uint32_t bit, bool value) {
  const uint64_t m = uint64_t(1) << (bit & 63);
  row[bit >> 6] = value ? (row[bit >> 6] | m) : (row[bit >> 6] & ~m);
}

// Calls fn(y) for each set bit of row in [begin, end), ascending.
template <typename Fn>
void ForEachBit(const uint64_t* row, uint32_t begin, uint32_t end, Fn&& fn) {
  if (begin >= end) return;
  const uint32_t wb = begin >> 6, we = (end - 1) >> 6;
  for (uint32_t w = wb; w <= we; ++w) {
    uint64_t v = row[w];
    if (w == wb) v &= ~uint64_t(0) << (begin & 63);
    if (w == we && (end & 63) != 0) v &= (uint64_t(1) << (end & 63)) - 1;
    while (v) {
      fn(w * 64 + uint32_t(std::countr_zero(v)));
      v &= v - 1;
    }
  }
}

// Whether segment [a, b] meets the box [lo, hi] (slab clipping).
bool SegmentMeetsBox(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& lo,
                     const glm::dvec3& hi) {
  double t0 = 0.0, t1 = 1.0;
  for (int axis = 0; axis < 3; ++axis) {
    const double d = b[axis] - a[axis];
    if (std::abs(d) < 1e-12) {
      if (a[axis] < lo[axis] || a[axis] > hi[axis]) return false;
      continue;
    }
    double u = (lo[axis] - a[axis]) / d, v = (hi[axis] - a[axis]) / d;
    if (u > v) std::swap(u, v);
    t0 = std::max(t0, u);
    t1 = std::min(t1, v);
    if (t0 > t1) return false;
  }
  return true;
}

// A cell: corners c0, c1 (voxel indices of the whole grid, inclusive) and the voxels it owns,
// [o0, o1), within the job's grid.
struct Cell {
  glm::uvec3 c0, c1, o0, o1;
};

}  // namespace

// The state of one Decide call: the block's corner planes and a cache of the other points.
class WindingRefiner::Block {
 public:
  // x_begin: the caller's first slab, in grid coordinates.
  Block(const WindingRefiner& refiner, uint32_t x_begin, const uint64_t* uncertain,
        const YColumnCrossings& columns, uint64_t* decided)
      : r_(refiner),
        d_(refiner.dims_),
        off_(refiner.offset_),
        rw_((size_t(d_.y) + 63) / 64),
        x_begin_(x_begin),
        uncertain_(uncertain),
        columns_(columns),
        decided_(decided),
        ys_(Lattice(off_.y, off_.y + d_.y, refiner.cell_)),
        zs_(Lattice(off_.z, off_.z + d_.z, refiner.cell_)) {}

  // The cell layer with corners at slabs xb and x1, its slabs [ob, oe) (a part of it at the
  // ends of the caller's range), grid coordinates.
  void Run(uint32_t xb, uint32_t ob, uint32_t oe, uint32_t x1) {
    if (plane_x_[1] == xb) {
      std::swap(planes_[0], planes_[1]);
      plane_x_[0] = xb;
    } else {
      ResetPlane(0, xb);
    }
    ResetPlane(1, x1);
    cache_.clear();
    for (size_t iz = 0; iz + 1 < zs_.size(); ++iz)
      for (size_t iy = 0; iy + 1 < ys_.size(); ++iy) {
        Cell cell;
        cell.c0 = {xb, ys_[iy], zs_[iz]};
        cell.c1 = {x1, ys_[iy + 1], zs_[iz + 1]};
        cell.o0 = {ob, std::max(cell.c0.y, off_.y), std::max(cell.c0.z, off_.z)};
        cell.o1 = {oe, std::min(cell.c1.y, off_.y + d_.y), std::min(cell.c1.z, off_.z + d_.z)};
        Process(cell);
      }
  }

 private:
  // Rows and their bits are the job's: grid x, z and y less the offset.
  const uint64_t* Row(const uint64_t* rows, uint32_t x, uint32_t z) const {
    return rows + (size_t(x - x_begin_) * d_.z + (z - off_.z)) * rw_;
  }
  uint64_t* DecidedRow(uint32_t x, uint32_t z) const {
    return decided_ + (size_t(x - x_begin_) * d_.z + (z - off_.z)) * rw_;
  }

  void ResetPlane(int i, uint32_t x) {
    plane_x_[i] = x;
    planes_[i].assign(ys_.size() * zs_.size(), std::numeric_limits<double>::quiet_NaN());
  }

  double Evaluate(glm::uvec3 p) const {
    return r_.field_->Evaluate(glm::dvec3(p) - glm::dvec3(off_) + 0.5);
  }

  // w at voxel center p: a top corner from its plane, any other point from the cache.
  double W(glm::uvec3 p) {
    const uint32_t cell = r_.cell_;
    const bool on_lattice = p.y % cell == 0 && p.z % cell == 0;
    for (int i = 0; i < 2; ++i)
      if (on_lattice && p.x == plane_x_[i]) {
        const size_t iy = (p.y - ys_[0]) / cell, iz = (p.z - zs_[0]) / cell;
        double& w = planes_[i][iz * ys_.size() + iy];
        if (std::isnan(w)) w = Evaluate(p);
        return w;
      }
    const uint64_t key = (uint64_t(p.x) << 42) ^ (uint64_t(p.z) << 21) ^ p.y;
    const auto [it, inserted] = cache_.try_emplace(key, 0.0);
    if (inserted) it->second = Evaluate(p);
    return it->second;
  }

  // The crossings of column (x, z) in (y0, y1], sorted, in grid coordinates (none outside the
  // job's grid: the mesh does not reach there).
  const std::vector<ColumnCrossing>& Crossings(uint32_t x, uint32_t z, uint32_t y0, uint32_t y1) {
    crossings_.clear();
    if (x < off_.x || x >= off_.x + d_.x || z < off_.z || z >= off_.z + d_.z) return crossings_;
    scratch_.clear();
    columns_(x - off_.x, z - off_.z, &scratch_);
    for (ColumnCrossing c : scratch_) {
      c.k += off_.y;
      if (c.k > y0 && c.k <= y1) crossings_.push_back(c);
    }
    std::sort(crossings_.begin(), crossings_.end(),
              [](const ColumnCrossing& a, const ColumnCrossing& b) { return a.k < b.k; });
    return crossings_;
  }

  int SignedCrossings(uint32_t x, uint32_t z, uint32_t y0, uint32_t y1) {
    int j = 0;
    for (const ColumnCrossing& c : Crossings(x, z, y0, y1)) j += c.sign;
    return j;
  }

  bool AnyUncertain(const Cell& c) const {
    for (uint32_t x = c.o0.x; x < c.o1.x; ++x)
      for (uint32_t z = c.o0.z; z < c.o1.z; ++z)
        if (AnyBitIn(Row(uncertain_, x, z), c.o0.y - off_.y, c.o1.y - off_.y)) return true;
    return false;
  }

  void EvaluateAll(const Cell& c) {
    for (uint32_t x = c.o0.x; x < c.o1.x; ++x)
      for (uint32_t z = c.o0.z; z < c.o1.z; ++z)
        ForEachBit(Row(uncertain_, x, z), c.o0.y - off_.y, c.o1.y - off_.y, [&](uint32_t y) {
          SetBit(DecidedRow(x, z), y, W({x, y + off_.y, z}) >= 0.5);
        });
  }

  void Split(const Cell& c) {
    std::array<Cell, 2> halves[3];
    int parts[3];
    for (int a = 0; a < 3; ++a) {
      if (c.c1[a] - c.c0[a] < 2) {
        halves[a][0] = c;
        parts[a] = 1;
        continue;
      }
      const uint32_t m = (c.c0[a] + c.c1[a]) / 2;
      halves[a][0] = halves[a][1] = c;
      halves[a][0].c1[a] = m;
      halves[a][0].o1[a] = std::min(m, c.o1[a]);
      halves[a][1].c0[a] = m;
      halves[a][1].o0[a] = std::max(m, c.o0[a]);
      parts[a] = 2;
    }
    for (int i = 0; i < parts[0]; ++i)
      for (int j = 0; j < parts[1]; ++j)
        for (int k = 0; k < parts[2]; ++k) {
          Cell child;
          for (int a = 0; a < 3; ++a) {
            const Cell& h = halves[a][a == 0 ? i : a == 1 ? j : k];
            child.c0[a] = h.c0[a];
            child.c1[a] = h.c1[a];
            child.o0[a] = h.o0[a];
            child.o1[a] = h.o1[a];
          }
          Process(child);
        }
  }

  void Process(const Cell& c) {
    if (!AnyUncertain(c)) return;
    const glm::uvec3 size = c.c1 - c.c0;
    const bool splittable = size.x >= 2 || size.y >= 2 || size.z >= 2;
    if (!splittable) {  // its voxels are its corners
      EvaluateAll(c);
      return;
    }
    // D from the bottom face (J counts crossings above it) and from the top face (crossings
    // below it, subtracted): the surface cutting one of the two faces makes that one jump, so
    // the smoother is taken.
    double bottom[8], top[8];
    int totals[4];
    for (int col = 0; col < 4; ++col) {
      const uint32_t x = col & 1 ? c.c1.x : c.c0.x, z = col & 2 ? c.c1.z : c.c0.z;
      totals[col] = c.c1.y > c.c0.y ? SignedCrossings(x, z, c.c0.y, c.c1.y) : 0;
    }
    double spread[2];
    for (int ref = 0; ref < 2; ++ref) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      double* d = ref == 0 ? bottom : top;
      for (int i = 0; i < 8; ++i) {
        const glm::uvec3 p{i & 1 ? c.c1.x : c.c0.x, i & 2 ? c.c1.y : c.c0.y, i & 4 ? c.c1.z : c.c0.z};
        const int total = totals[(i & 1) | ((i & 4) >> 1)];
        d[i] = W(p) + (ref == 0 ? ((i & 2) ? -total : 0) : ((i & 2) ? 0 : total));
        lo = std::min(lo, d[i]);
        hi = std::max(hi, d[i]);
      }
      spread[ref] = hi - lo;
    }
    const bool from_top = spread[1] < spread[0];
    const double* dc = from_top ? top : bottom;
    if (spread[from_top ? 1 : 0] > r_.options_.smooth_spread || r_.NearBoundary(c.c0, c.c1)) {
      if (splittable) {
        Split(c);
      } else {
        EvaluateAll(c);
      }
      return;
    }
    const glm::dvec3 span(std::max(1u, size.x), std::max(1u, size.y), std::max(1u, size.z));
    // Small cells interpolate well: their voxels near 1/2 are evaluated instead of split
    // into cells whose every voxel would be.
    const uint32_t extent = std::max({size.x, size.y, size.z});
    const bool split_near_half = extent > 2;
    const double margin = r_.options_.margin * (extent > 2 ? 1.0 : 0.25);
    for (uint32_t x = c.o0.x; x < c.o1.x; ++x) {
      const double tx = (double(x) - c.c0.x) / span.x;
      for (uint32_t z = c.o0.z; z < c.o1.z; ++z) {
        const uint64_t* row = Row(uncertain_, x, z);
        if (!AnyBitIn(row, c.o0.y - off_.y, c.o1.y - off_.y)) continue;
        const double tz = (double(z) - c.c0.z) / span.z;
        // D along the row: linear in y between its bilinear values on the cell's two y faces.
        auto face = [&](int y_bit) {
          const double a = dc[y_bit] * (1 - tx) + dc[y_bit | 1] * tx;
          const double b = dc[y_bit | 4] * (1 - tx) + dc[y_bit | 5] * tx;
          return a * (1 - tz) + b * tz;
        };
        const double d0 = face(0), d1 = face(2);
        const std::vector<ColumnCrossing>& crossings = Crossings(x, z, c.c0.y, c.c1.y);
        size_t next = 0;
        // From the top face: w = D - (crossings in (y, y1]) = D + J(y) - J(y1).
        int j = 0;
        if (from_top)
          for (const ColumnCrossing& crossing : crossings) j -= crossing.sign;
        bool refine = false;
        uint64_t* out = DecidedRow(x, z);
        ForEachBit(row, c.o0.y - off_.y, c.o1.y - off_.y, [&](uint32_t job_y) {
          if (refine) return;
          const uint32_t y = job_y + off_.y;
          for (; next < crossings.size() && crossings[next].k <= y; ++next) j += crossings[next].sign;
          const double ty = (double(y) - c.c0.y) / span.y;
          const double w = j + d0 * (1 - ty) + d1 * ty;
          if (std::abs(w - 0.5) < margin) {
            if (split_near_half) {
              refine = true;
              return;
            }
            SetBit(out, job_y, W({x, y, z}) >= 0.5);
            return;
          }
          SetBit(out, job_y, w >= 0.5);
        });
        if (refine) {
          Split(c);
          return;
        }
      }
    }
  }

  const WindingRefiner& r_;
  const glm::uvec3 d_, off_;
  const size_t rw_;
  const uint32_t x_begin_;
  const uint64_t* const uncertain_;
  const YColumnCrossings& columns_;
  uint64_t* const decided_;
  const std::vector<uint32_t> ys_, zs_;
  std::array<std::vector<double>, 2> planes_;
  std::array<uint32_t, 2> plane_x_{UINT32_MAX, UINT32_MAX};
  std::unordered_map<uint64_t, double> cache_;
  std::vector<ColumnCrossing> scratch_, crossings_;
};

WindingRefiner::~WindingRefiner() = default;

uint32_t WindingRefiner::CellFor(const std::vector<glm::dvec3>& positions,
                                 const WindingRefineOptions& options) {
  if (options.cell != 0) return std::bit_ceil(std::max(2u, options.cell));
  if (positions.empty()) return 2;
  glm::dvec3 lo = positions[0], hi = positions[0];
  for (const glm::dvec3& p : positions) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  const double longest = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  return std::clamp(std::bit_ceil(uint32_t(std::clamp(longest / 32.0, 1.0, 1e6))), 2u, 64u);
}

StatusOr<std::unique_ptr<WindingRefiner>> WindingRefiner::Create(
    const PreparedMesh& mesh, const std::vector<glm::dvec3>& positions, glm::uvec3 dims,
    glm::uvec3 offset, const WindingRefineOptions& options) {
  std::unique_ptr<WindingRefiner> r(new WindingRefiner());
  ASSIGN_OR_RETURN(r->field_, FastWindingNumber::Create(std::span<const glm::dvec3>(positions),
                                                        std::span<const glm::uvec3>(mesh.triangles),
                                                        options.field));
  r->dims_ = glm::max(dims, glm::uvec3(1));
  r->offset_ = offset;
  r->options_ = options;
  r->cell_ = CellFor(positions, r->options_);

  // Boundary edges: where the uses of an edge in its two directions do not cancel.
  std::vector<std::pair<uint64_t, int>> uses;
  uses.reserve(mesh.triangles.size() * 3);
  for (const glm::uvec3& t : mesh.triangles)
    for (int e = 0; e < 3; ++e) {
      const uint32_t a = t[e], b = t[(e + 1) % 3];
      uses.push_back({EdgeKey(a, b), a < b ? 1 : -1});
    }
  std::sort(uses.begin(), uses.end(),
            [](const auto& l, const auto& rr) { return l.first < rr.first; });
  for (size_t i = 0; i < uses.size();) {
    size_t j = i;
    int sum = 0;
    for (; j < uses.size() && uses[j].first == uses[i].first; ++j) sum += uses[j].second;
    if (sum != 0) {
      const glm::dvec3 a = positions[uint32_t(uses[i].first >> 32)];
      const glm::dvec3 b = positions[uint32_t(uses[i].first)];
      r->segments_.push_back({a, b, glm::min(a, b), glm::max(a, b)});
    }
    i = j;
  }
  const uint32_t cell = r->cell_;
  r->buckets_ = (r->dims_ + cell - 1u) / cell;
  const glm::uvec3 nb = r->buckets_;
  auto bucket_range = [&](const glm::dvec3& lo, const glm::dvec3& hi, glm::uvec3* b0, glm::uvec3* b1) {
    for (int a = 0; a < 3; ++a) {
      const double l = std::floor((lo[a] - 1.5) / cell), h = std::floor((hi[a] + 1.5) / cell);
      (*b0)[a] = uint32_t(std::clamp(l, 0.0, double(nb[a] - 1)));
      (*b1)[a] = uint32_t(std::clamp(h, 0.0, double(nb[a] - 1)));
    }
  };
  const size_t bucket_count = size_t(nb.x) * nb.y * nb.z;
  r->bucket_offsets_.assign(bucket_count + 1, 0);
  for (int fill = 0; fill < 2; ++fill) {
    for (uint32_t s = 0; s < r->segments_.size(); ++s) {
      glm::uvec3 b0, b1;
      bucket_range(r->segments_[s].lo, r->segments_[s].hi, &b0, &b1);
      for (uint32_t bz = b0.z; bz <= b1.z; ++bz)
        for (uint32_t by = b0.y; by <= b1.y; ++by)
          for (uint32_t bx = b0.x; bx <= b1.x; ++bx) {
            const size_t b = (size_t(bz) * nb.y + by) * nb.x + bx;
            if (fill == 0) {
              ++r->bucket_offsets_[b + 1];
            } else {
              r->bucket_segments_[r->bucket_offsets_[b]++] = s;
            }
          }
    }
    if (fill == 0) {
      for (size_t b = 0; b < bucket_count; ++b) r->bucket_offsets_[b + 1] += r->bucket_offsets_[b];
      r->bucket_segments_.resize(r->bucket_offsets_[bucket_count]);
    } else {
      for (size_t b = bucket_count; b > 0; --b) r->bucket_offsets_[b] = r->bucket_offsets_[b - 1];
      r->bucket_offsets_[0] = 0;
    }
  }
  return r;
}

uint64_t WindingRefiner::memory_bytes() const {
  return field_->memory_bytes() + segments_.capacity() * sizeof(Segment) +
         (bucket_offsets_.capacity() + bucket_segments_.capacity()) * sizeof(uint32_t);
}

bool WindingRefiner::NearBoundary(const glm::uvec3& lo, const glm::uvec3& hi) const {
  if (segments_.empty()) return false;
  // D need only be smooth between the corners' centers; a quarter voxel more for rounding.
  // Segments are in the job's grid units, the corners in the whole grid's.
  const glm::dvec3 box_lo = glm::dvec3(lo) - glm::dvec3(offset_) + 0.25;
  const glm::dvec3 box_hi = glm::dvec3(hi) - glm::dvec3(offset_) + 0.75;
  glm::uvec3 b0, b1;
  for (int a = 0; a < 3; ++a) {
    b0[a] = uint32_t(std::clamp(std::floor(box_lo[a] / cell_), 0.0, double(buckets_[a] - 1)));
    b1[a] = uint32_t(std::clamp(std::floor(box_hi[a] / cell_), 0.0, double(buckets_[a] - 1)));
  }
  for (uint32_t bz = b0.z; bz <= b1.z; ++bz)
    for (uint32_t by = b0.y; by <= b1.y; ++by)
      for (uint32_t bx = b0.x; bx <= b1.x; ++bx) {
        const size_t b = (size_t(bz) * buckets_.y + by) * buckets_.x + bx;
        for (uint32_t i = bucket_offsets_[b]; i < bucket_offsets_[b + 1]; ++i) {
          const Segment& s = segments_[bucket_segments_[i]];
          if (s.lo.x <= box_hi.x && s.hi.x >= box_lo.x && s.lo.y <= box_hi.y && s.hi.y >= box_lo.y &&
              s.lo.z <= box_hi.z && s.hi.z >= box_lo.z && SegmentMeetsBox(s.a, s.b, box_lo, box_hi))
            return true;
        }
      }
  return false;
}

std::pair<uint32_t, uint32_t> WindingColumnSlabs(uint32_t cell, uint32_t offset, uint32_t nx,
                                                 uint32_t x_begin, uint32_t x_end) {
  if (x_begin >= x_end) return {x_begin, x_begin};
  // Grid coordinates of the cells' corner slabs, back to the job's, within it.
  const uint64_t first = uint64_t(x_begin + offset) / cell * cell;
  const uint64_t last = uint64_t(x_end - 1 + offset) / cell * cell + cell;
  const uint64_t begin = std::max<uint64_t>(first, offset) - offset;
  const uint64_t end = std::min<uint64_t>(last + 1, uint64_t(offset) + nx) - offset;
  return {uint32_t(begin), uint32_t(end)};
}

std::pair<uint32_t, uint32_t> WindingRefiner::CellRange(uint32_t x_begin, uint32_t x_end,
                                                        size_t part, size_t parts) const {
  if (x_begin >= x_end) return {x_begin, x_begin};
  const uint64_t first = (uint64_t(x_begin) + offset_.x) / cell_;
  const uint64_t cells = (uint64_t(x_end) - 1 + offset_.x) / cell_ + 1 - first;
  const uint64_t per = (cells + parts - 1) / parts;
  auto job_x = [&](uint64_t c) {
    const uint64_t g = std::min((first + c) * cell_, uint64_t(x_end) + offset_.x);
    return uint32_t(std::max(g, uint64_t(x_begin) + offset_.x) - offset_.x);
  };
  return {job_x(std::min(cells, part * per)), job_x(std::min(cells, (part + 1) * per))};
}

void WindingRefiner::Decide(uint32_t x_begin, uint32_t x_end, const uint64_t* uncertain,
                            const YColumnCrossings& columns, uint64_t* decided) const {
  const uint32_t gb = x_begin + offset_.x, ge = x_end + offset_.x;
  Block block(*this, gb, uncertain, columns, decided);
  // Cells aligned to the whole grid, corners on their first slab and the next cell's.
  for (uint32_t xb = gb / cell_ * cell_; xb < ge; xb += cell_)
    block.Run(xb, std::max(xb, gb), std::min(xb + cell_, ge), xb + cell_);
}

}  // namespace voxel::gpu
