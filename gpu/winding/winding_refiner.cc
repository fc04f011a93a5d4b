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

// Lattice of top-cell corners along one axis of n voxels: 0, cell, 2 cell, ... and n - 1.
std::vector<uint32_t> Lattice(uint32_t n, uint32_t cell) {
  std::vector<uint32_t> out;
  for (uint32_t v = 0; v < n; v += cell) out.push_back(v);
  if (out.back() != n - 1) out.push_back(n - 1);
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

// A cell: corners c0, c1 (voxel indices, inclusive) and the voxels it owns, [o0, o1).
struct Cell {
  glm::uvec3 c0, c1, o0, o1;
};

}  // namespace

// The state of one Decide call: the block's corner planes and a cache of the other points.
class WindingRefiner::Block {
 public:
  Block(const WindingRefiner& refiner, uint32_t x_begin, const uint64_t* uncertain,
        const YColumnCrossings& columns, uint64_t* decided)
      : r_(refiner),
        d_(refiner.dims_),
        rw_((size_t(d_.y) + 63) / 64),
        x_begin_(x_begin),
        uncertain_(uncertain),
        columns_(columns),
        decided_(decided),
        ys_(Lattice(d_.y, refiner.cell_)),
        zs_(Lattice(d_.z, refiner.cell_)) {}

  // The cell layer with corners at slabs xb and x1, its slabs [ob, oe) (a part of it at the
  // ends of the caller's range).
  void Run(uint32_t xb, uint32_t ob, uint32_t oe, uint32_t x1) {
    if (plane_x_[1] == xb) {
      std::swap(planes_[0], planes_[1]);
      plane_x_[0] = xb;
    } else {
      ResetPlane(0, xb);
    }
    ResetPlane(1, x1);
    cache_.clear();
    for (size_t iz = 0; iz + 1 < std::max<size_t>(2, zs_.size()); ++iz)
      for (size_t iy = 0; iy + 1 < std::max<size_t>(2, ys_.size()); ++iy) {
        Cell cell;
        cell.c0 = {xb, ys_[iy], zs_[iz]};
        cell.c1 = {x1, ys_[std::min(iy + 1, ys_.size() - 1)], zs_[std::min(iz + 1, zs_.size() - 1)]};
        cell.o0 = {ob, cell.c0.y, cell.c0.z};
        cell.o1 = {oe, iy + 2 >= ys_.size() ? d_.y : cell.c1.y, iz + 2 >= zs_.size() ? d_.z : cell.c1.z};
        Process(cell);
      }
  }

 private:
  const uint64_t* Row(const uint64_t* rows, uint32_t x, uint32_t z) const {
    return rows + (size_t(x - x_begin_) * d_.z + z) * rw_;
  }
  uint64_t* DecidedRow(uint32_t x, uint32_t z) const {
    return decided_ + (size_t(x - x_begin_) * d_.z + z) * rw_;
  }

  void ResetPlane(int i, uint32_t x) {
    plane_x_[i] = x;
    planes_[i].assign(ys_.size() * zs_.size(), std::numeric_limits<double>::quiet_NaN());
  }

  double Evaluate(glm::uvec3 p) const { return r_.field_->Evaluate(glm::dvec3(p) + 0.5); }

  // w at voxel center p: a top corner from its plane, any other point from the cache.
  double W(glm::uvec3 p) {
    const uint32_t cell = r_.cell_;
    const bool on_y = p.y % cell == 0 || p.y == d_.y - 1, on_z = p.z % cell == 0 || p.z == d_.z - 1;
    for (int i = 0; i < 2; ++i)
      if (on_y && on_z && p.x == plane_x_[i]) {
        const size_t iy = p.y % cell == 0 ? p.y / cell : ys_.size() - 1;
        const size_t iz = p.z % cell == 0 ? p.z / cell : zs_.size() - 1;
        double& w = planes_[i][iz * ys_.size() + iy];
        if (std::isnan(w)) w = Evaluate(p);
        return w;
      }
    const uint64_t key = (uint64_t(p.x) << 42) ^ (uint64_t(p.z) << 21) ^ p.y;
    const auto [it, inserted] = cache_.try_emplace(key, 0.0);
    if (inserted) it->second = Evaluate(p);
    return it->second;
  }

  // The crossings of column (x, z) in (y0, y1], sorted.
  const std::vector<ColumnCrossing>& Crossings(uint32_t x, uint32_t z, uint32_t y0, uint32_t y1) {
    scratch_.clear();
    columns_(x, z, &scratch_);
    crossings_.clear();
    for (const ColumnCrossing& c : scratch_)
      if (c.k > y0 && c.k <= y1) crossings_.push_back(c);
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
        if (AnyBitIn(Row(uncertain_, x, z), c.o0.y, c.o1.y)) return true;
    return false;
  }

  void EvaluateAll(const Cell& c) {
    for (uint32_t x = c.o0.x; x < c.o1.x; ++x)
      for (uint32_t z = c.o0.z; z < c.o1.z; ++z)
        ForEachBit(Row(uncertain_, x, z), c.o0.y, c.o1.y,
                   [&](uint32_t y) { SetBit(DecidedRow(x, z), y, W({x, y, z}) >= 0.5); });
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
    double dc[8];
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (int i = 0; i < 8; ++i) {
      const glm::uvec3 p{i & 1 ? c.c1.x : c.c0.x, i & 2 ? c.c1.y : c.c0.y, i & 4 ? c.c1.z : c.c0.z};
      dc[i] = W(p) - ((i & 2) && p.y > c.c0.y ? SignedCrossings(p.x, p.z, c.c0.y, p.y) : 0);
      lo = std::min(lo, dc[i]);
      hi = std::max(hi, dc[i]);
    }
    if (hi - lo > r_.options_.smooth_spread || r_.NearBoundary(c.c0, c.c1)) {
      if (splittable) {
        Split(c);
      } else {
        EvaluateAll(c);
      }
      return;
    }
    const glm::dvec3 span(std::max(1u, size.x), std::max(1u, size.y), std::max(1u, size.z));
    const double margin = r_.options_.margin;
    for (uint32_t x = c.o0.x; x < c.o1.x; ++x) {
      const double tx = (double(x) - c.c0.x) / span.x;
      for (uint32_t z = c.o0.z; z < c.o1.z; ++z) {
        const uint64_t* row = Row(uncertain_, x, z);
        if (!AnyBitIn(row, c.o0.y, c.o1.y)) continue;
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
        int j = 0;
        bool refine = false;
        uint64_t* out = DecidedRow(x, z);
        ForEachBit(row, c.o0.y, c.o1.y, [&](uint32_t y) {
          if (refine) return;
          for (; next < crossings.size() && crossings[next].k <= y; ++next) j += crossings[next].sign;
          const double ty = (double(y) - c.c0.y) / span.y;
          const double w = j + d0 * (1 - ty) + d1 * ty;
          if (std::abs(w - 0.5) < margin) {
            if (splittable) {
              refine = true;
              return;
            }
            SetBit(out, y, W({x, y, z}) >= 0.5);
            return;
          }
          SetBit(out, y, w >= 0.5);
        });
        if (refine) {
          Split(c);
          return;
        }
      }
    }
  }

  const WindingRefiner& r_;
  const glm::uvec3 d_;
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

uint32_t WindingRefiner::CellFor(glm::uvec3 dims, const WindingRefineOptions& options) {
  if (options.cell != 0) return std::bit_ceil(std::max(2u, options.cell));
  const uint32_t longest = std::max({dims.x, dims.y, dims.z});
  return std::clamp(std::bit_ceil(std::max(1u, longest / 32)), 2u, 64u);
}

StatusOr<std::unique_ptr<WindingRefiner>> WindingRefiner::Create(
    const PreparedMesh& mesh, const std::vector<glm::dvec3>& positions, glm::uvec3 dims,
    const WindingRefineOptions& options) {
  std::unique_ptr<WindingRefiner> r(new WindingRefiner());
  ASSIGN_OR_RETURN(r->field_, FastWindingNumber::Create(std::span<const glm::dvec3>(positions),
                                                        std::span<const glm::uvec3>(mesh.triangles),
                                                        options.field));
  r->dims_ = glm::max(dims, glm::uvec3(1));
  r->options_ = options;
  r->cell_ = CellFor(dims, r->options_);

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
      r->segments_.push_back({glm::min(a, b), glm::max(a, b)});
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
  // The cell's centers, a voxel beyond them on every side.
  const glm::dvec3 box_lo = glm::dvec3(lo) - 0.5, box_hi = glm::dvec3(hi) + 1.5;
  glm::uvec3 b0, b1;
  for (int a = 0; a < 3; ++a) {
    b0[a] = std::min(buckets_[a] - 1, lo[a] / cell_);
    b1[a] = std::min(buckets_[a] - 1, hi[a] / cell_);
  }
  for (uint32_t bz = b0.z; bz <= b1.z; ++bz)
    for (uint32_t by = b0.y; by <= b1.y; ++by)
      for (uint32_t bx = b0.x; bx <= b1.x; ++bx) {
        const size_t b = (size_t(bz) * buckets_.y + by) * buckets_.x + bx;
        for (uint32_t i = bucket_offsets_[b]; i < bucket_offsets_[b + 1]; ++i) {
          const Segment& s = segments_[bucket_segments_[i]];
          if (s.lo.x <= box_hi.x && s.hi.x >= box_lo.x && s.lo.y <= box_hi.y && s.hi.y >= box_lo.y &&
              s.lo.z <= box_hi.z && s.hi.z >= box_lo.z)
            return true;
        }
      }
  return false;
}

std::pair<uint32_t, uint32_t> WindingRefiner::ColumnSlabs(uint32_t x_begin, uint32_t x_end) const {
  if (x_begin >= x_end) return {x_begin, x_begin};
  const uint32_t first = x_begin / cell_ * cell_;
  const uint64_t last = std::min<uint64_t>(uint64_t((x_end - 1) / cell_ * cell_) + cell_, dims_.x - 1);
  return {first, uint32_t(last + 1)};
}

void WindingRefiner::Decide(uint32_t x_begin, uint32_t x_end, const uint64_t* uncertain,
                            const YColumnCrossings& columns, uint64_t* decided) const {
  Block block(*this, x_begin, uncertain, columns, decided);
  // Cells aligned to the grid, corners on their first slab and the next cell's (or the last).
  for (uint32_t xb = x_begin / cell_ * cell_; xb < x_end; xb += cell_) {
    const uint32_t x1 = uint32_t(std::min<uint64_t>(uint64_t(xb) + cell_, dims_.x - 1));
    block.Run(xb, std::max(xb, x_begin), std::min(xb + cell_, x_end), x1);
  }
}

}  // namespace voxel::gpu
