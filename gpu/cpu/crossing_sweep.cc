#include "gpu/cpu/crossing_sweep.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <bit>
#include <mutex>
#include <type_traits>

#include "common/huge_page_allocator.h"
#include "gpu/cpu/column_raster.h"
#include "gpu/grid_space.h"
#include "gpu/job_memory.h"
#include "gpu/parallel_for.h"
#include "gpu/vote.h"
#include "gpu/voxelizer.h"
#include "gpu/winding/winding_refiner.h"

namespace voxel::gpu {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

// Takes over, for the calling thread, the room of *v from its size up to `n` elements (at most
// its capacity) before the thread pushes into it, when that room is at most kClaimBytes. A
// buffer kept from the last job was last read by another thread (the sort by column), so its
// lines may sit in that core's caches; pushing into them one element at a time waits on the
// other core for each line, which made a helper thread's share of a small job's collection 1.3x
// the calling thread's (docs/benchmarks.md). A memset takes the lines over in bulk. A larger
// room is mostly out of the caches anyway: claiming it only writes it twice (teapot at 1024^3:
// 3% slower) and faults in what was reserved beyond the job's use.
constexpr size_t kClaimBytes = size_t(2) << 20;
template <typename T>
void ClaimRoom(BigVector<T>* v, size_t n) {
  const size_t end = std::min(n, v->capacity());
  if (end > v->size() && (end - v->size()) * sizeof(T) <= kClaimBytes)
    std::memset(static_cast<void*>(v->data() + v->size()), 0, (end - v->size()) * sizeof(T));
}

// Signals of one axis's vote input, as bits of a toggle mask.
constexpr uint8_t kSolid = 1, kFull = 2, kHalf = 4;

// One covered column crossing of one group: the first voxel it toggles, already clipped to the
// group's range along the axis (k0 == range end: it toggles nothing but still counts in an open
// pass's crossing totals).
struct Crossing {
  uint32_t k0;
  uint32_t group_front;  // group << 1 | front-facing
};

// Column keys put each x slab's columns together for Y and Z: X (u=y, v=z): y + ny z;
// Y (u=z, v=x): z + nz x; Z (u=x, v=y): y + ny x.
uint32_t ColumnKey(int axis, uint32_t i, uint32_t j, uint32_t nu, uint32_t nv) {
  return axis == 2 ? j + nv * i : i + nu * j;
}

struct KeyedCrossing {
  uint32_t key;
  Crossing crossing;
};

struct AxisCrossings {
  BigVector<uint32_t> offsets;  // per column key: its crossings are [offsets[c], offsets[c + 1])
  BigVector<Crossing> crossings;
};

using KeyedParts = std::vector<BigVector<KeyedCrossing>>;  // per thread, before sorting by column

struct JobTables {
  std::vector<uint32_t> group_of_triangle;
  std::vector<uint32_t> pass_of_group;
  std::vector<glm::i64vec3> snapped;  // each position snapped once (SnapCorner)
};

// for_collection: with what the rasterization takes (the snapped corners, each triangle's group)
// besides each group's pass.
JobTables MakeJobTables(const SweepInput& in, bool for_collection = true) {
  const PreparedMesh& mesh = *in.mesh;
  const PassPlan& plan = *in.plan;
  JobTables tables;
  if (for_collection) {
    const std::vector<glm::dvec3>& positions = *in.positions;
    tables.snapped.resize(positions.size());
    ParallelFor(positions.size(), in.threads, [&](size_t b, size_t e) {
      for (size_t v = b; v < e; ++v) tables.snapped[v] = SnapCorner(positions[v], in.subpixel_bits);
    });
    tables.group_of_triangle.resize(mesh.triangles.size());
    for (uint32_t g = 0; g < mesh.groups.size(); ++g) {
      const Group& group = mesh.groups[g];
      std::fill_n(tables.group_of_triangle.begin() + group.first_triangle, group.triangle_count, g);
    }
  }
  tables.pass_of_group.resize(mesh.groups.size());
  for (uint32_t p = 0; p < plan.passes.size(); ++p)
    for (uint32_t g : plan.passes[p].groups) tables.pass_of_group[g] = p;
  return tables;
}

// The slab range [x_begin, x_end) of Y and Z crossings one collection holds; X always holds
// every column.
struct SlabRange {
  uint32_t x_begin = 0, x_end = 0;
};

// The x coordinate of a hit's column for the Y and Z axes (Y: v = x; Z: u = x).
uint32_t HitX(int axis, const ColumnHit& hit) { return axis == 1 ? hit.j : hit.i; }

// The x slabs whose column centers a triangle (grid units) may cover, with a slab of margin on
// each side for snapping, clamped to [0, nx).
SlabRange TriangleSlabs(const glm::dvec3 (&p)[3], uint32_t nx) {
  const double lo = std::min({p[0].x, p[1].x, p[2].x}), hi = std::max({p[0].x, p[1].x, p[2].x});
  const double begin = std::clamp(std::floor(lo) - 1.0, 0.0, double(nx));
  const double end = std::clamp(std::floor(hi) + 2.0, 0.0, double(nx));
  return {uint32_t(begin), uint32_t(end)};
}

// `visit(chunk, t, p)` sees each triangle t (grid positions p) on the thread of its chunk
// (chunk < in.threads) before it is rasterized: a pass over the triangles that rides along.
struct NoVisit {
  void operator()(size_t, size_t, const glm::dvec3 (&)[3]) const {}
};

// What a few thousand triangles spread evenly (all of a small mesh) say of a job, at a small
// part of a pass's cost: the crossings each axis's columns expect (ExpectedColumns), and the
// triangles cut into ranges of about equal work, one per thread, each with its own expectation.
// Equal counts of triangles are not equal work: 2CylinderEngine's first half of triangles holds
// 293k of its 355k crossings at 256^3 (its threads took 8.2 and 4.4 ms), and teapot's 992
// triangles hold 118k, too few triangles to be split by count at all.
// The share of the Y and Z crossings' budget a job's sample may expect for its three axes to be
// collected in one pass (the sample's error, and the parts' room, take the rest).
constexpr double kTogetherShare = 0.85;

struct SampledJob {
  std::array<double, 3> crossings{0.0, 0.0, 0.0};
  std::vector<size_t> cuts;  // range r is [cuts[r], cuts[r + 1])
  std::vector<std::array<double, 3>> range_crossings;
};

// Of `triangles` over `positions` (grid units), cut for `threads`; with `finite`, triangles with
// an index out of range or a corner not finite count as no work (the input mesh's).
SampledJob SampleJob(const std::vector<glm::uvec3>& triangles,
                     const std::vector<glm::dvec3>& positions, unsigned threads,
                     const std::vector<uint8_t>* finite = nullptr) {
  const size_t n = triangles.size();
  constexpr size_t kSamples = 4096;
  // A triangle's work in crossings: its fetch, snapping and setup cost about four (measured on
  // bun_zipper, 2CylinderEngine and teapot at 256^3); and below about 16k crossings' worth a
  // second thread's handover costs more than it saves.
  constexpr double kTriangleWork = 4.0, kSplitWork = 16384.0;
  const size_t stride = std::max<size_t>(1, n / kSamples);
  std::vector<std::array<double, 3>> columns;  // per sample
  std::vector<double> work_before{0.0};        // per sample, and the total
  // The samples lie far apart in memory, a few cache misses each: fetched a few samples ahead
  // (the triangle first, then its corners), so that the misses overlap.
  constexpr size_t kAhead = 8;
  auto usable = [&](const glm::uvec3& tri) {
    for (int c = 0; c < 3; ++c)
      if (tri[c] >= positions.size() || (finite != nullptr && !(*finite)[tri[c]])) return false;
    return true;
  };
  for (size_t t = 0; t < n; t += stride) {
    if (const size_t ahead = t + 2 * kAhead * stride; ahead < n) __builtin_prefetch(&triangles[ahead]);
    if (const size_t ahead = t + kAhead * stride; ahead < n)
      for (int c = 0; c < 3; ++c)
        if (triangles[ahead][c] < positions.size()) __builtin_prefetch(&positions[triangles[ahead][c]]);
    const glm::uvec3 tri = triangles[t];
    std::array<double, 3>& c = columns.emplace_back();
    if (usable(tri)) {
      const glm::dvec3 p[3] = {positions[tri[0]], positions[tri[1]], positions[tri[2]]};
      for (int axis = 0; axis < 3; ++axis) c[axis] = ExpectedColumns(p, axis) * double(stride);
    }
    work_before.push_back(work_before.back() + kTriangleWork * double(stride) + c[0] + c[1] + c[2]);
  }
  const double total = work_before.back();
  const size_t ranges = total < kSplitWork ? 1 : std::max(1u, threads);
  SampledJob job;
  job.cuts.assign(ranges + 1, n);
  job.cuts[0] = 0;
  job.range_crossings.assign(ranges, {0.0, 0.0, 0.0});
  size_t range = 0;
  for (size_t i = 0; i < columns.size(); ++i) {
    // Sample i stands for the triangles [i * stride, (i + 1) * stride).
    while (range + 1 < ranges && work_before[i] >= total * double(range + 1) / double(ranges))
      job.cuts[++range] = std::min(n, i * stride);
    for (int axis = 0; axis < 3; ++axis) {
      job.crossings[axis] += columns[i][axis];
      job.range_crossings[range][axis] += columns[i][axis];
    }
  }
  return job;
}

// One axis of a collection: the slabs whose columns it keeps (Y and Z; X keeps every column),
// keyed from the range's first slab (their keys put a slab's columns together), and where its
// crossings go, unsorted, one part per thread.
struct AxisCollection {
  int axis = 0;
  SlabRange slabs;
  KeyedParts* parts = nullptr;
  double expected = -1.0;  // crossings to reserve room for, over all threads; < 0: unknown
};

// Rasterizes the triangles `triangles` lists (all when null, `count` of them) along each axis of
// `axes`, each triangle snapped once for all of them. With yz_budget > 0, Y and Z stop being
// collected once the threads hold more than that many of their crossings (give or take a few
// thousand and a triangle's worth each): *over_budget is then set, and their parts are
// incomplete (X is always whole). The token's error, if it stops the rasterization (checked
// every few thousand triangles).
// With `sample` (only for all triangles: `triangles` null), the threads take its ranges and
// reserve what each range expects.
template <typename Visit = NoVisit>
Status RasterizeCrossings(const SweepInput& in, const JobTables& tables, bool split_open,
                          const uint32_t* triangles, size_t count,
                          const std::vector<AxisCollection>& axes, uint64_t yz_budget,
                          bool* over_budget, const CancelToken& cancel,
                          const SampledJob* sample = nullptr, Visit&& visit = Visit()) {
  const PreparedMesh& mesh = *in.mesh;
  const PassPlan& plan = *in.plan;
  const glm::uvec3 dims = in.grid.dims;
  struct AxisSetup {
    int axis;
    uint32_t nu, nv, n, key_base;
    SlabRange slabs;
    KeyedParts* parts;
  };
  std::vector<AxisSetup> setups;
  for (const AxisCollection& a : axes) {
    const auto frame = AxisFrame(a.axis);
    const uint32_t nu = dims[frame[0]], nv = dims[frame[1]];
    const uint32_t key_base = a.axis == 0 ? 0
                                          : ColumnKey(a.axis, a.axis == 1 ? 0 : a.slabs.x_begin,
                                                      a.axis == 1 ? a.slabs.x_begin : 0, nu, nv);
    setups.push_back({a.axis, nu, nv, dims[frame[2]], key_base, a.slabs, a.parts});
    a.parts->resize(std::max(1u, in.threads));
    for (auto& part : *a.parts) part.clear();
  }
  const std::vector<glm::dvec3>& positions = *in.positions;
  BitVolume* ties = in.tie_sink;
  std::atomic<bool> stopped{false}, over{false};
  std::atomic<uint64_t> yz_total{0};  // the threads' Y and Z crossings, as last reported
  const uint64_t report_step = std::clamp<uint64_t>(yz_budget / 16, 1, 4096);
  const bool ranged = sample != nullptr && triangles == nullptr;
  auto collect = [&](size_t chunk, size_t b, size_t e) {
    // The thread's parts are taken onto its stack for the loop: the threads' vectors lie side by
    // side, and pushing through them would share their cache lines between the threads.
    std::array<BigVector<KeyedCrossing>, 3> parts;
    for (size_t a = 0; a < setups.size(); ++a) parts[a].swap((*setups[a].parts)[chunk]);
    bool yz = true;  // this thread still collects Y and Z
    uint64_t yz_held = 0, yz_reported = 0;  // the Y and Z crossings its parts hold, and reported
    auto give_back = [&] {
      for (size_t a = 0; a < setups.size(); ++a) parts[a].swap((*setups[a].parts)[chunk]);
    };
    // A cold part would grow by doubling, first-touching about twice what it ends with (page
    // faults are most of a cold job here): it gets the room its axis expects, or what the chunk's
    // first triangles (an eighth of a small chunk) predict once they are in.
    const double share = double(e - b) / double(std::max<size_t>(1, count));
    for (size_t a = 0; a < setups.size(); ++a)
      if (axes[a].expected >= 0.0) {
        const double own = ranged ? sample->range_crossings[chunk][axes[a].axis]
                                  : axes[a].expected * share;
        // Y and Z never hold more than the budget, over all threads.
        const double expected =
            axes[a].axis == 0 || yz_budget == 0
                ? own
                : own * std::min(1.0, double(yz_budget) / std::max(1.0, axes[a].expected));
        const size_t room = size_t(expected * 1.25) + 1024;
        ClaimRoom(&parts[a], room);
        if (parts[a].capacity() < room) parts[a].reserve(room);
      }
    const size_t probe = std::min<size_t>(4095, (e - b) / 8);
    for (size_t index = b; index < e; ++index) {
      if (index - b == probe)
        for (size_t a = 0; a < setups.size(); ++a) {
          if (axes[a].expected >= 0.0) continue;
          const size_t predicted = parts[a].size() * (e - b) / (probe + 1) * 5 / 4 + 1024;
          ClaimRoom(&parts[a], predicted);
          if (parts[a].capacity() < predicted) parts[a].reserve(predicted);
        }
      if (((index - b) & 4095) == 4095 &&
          (stopped.load(std::memory_order_relaxed) || !cancel.Check().ok())) {
        stopped = true;
        give_back();
        return;
      }
      const size_t t = triangles != nullptr ? triangles[index] : index;
      const uint32_t g = tables.group_of_triangle[t];
      const Pass& pass = plan.passes[tables.pass_of_group[g]];
      const VoxelBox& box = plan.boxes[g];
      const bool keep_all = pass.open && split_open;  // totals count every crossing
      const glm::uvec3 tri = mesh.triangles[t];
      const glm::dvec3 &p0 = positions[tri[0]], &p1 = positions[tri[1]], &p2 = positions[tri[2]];
      if constexpr (!std::is_same_v<std::decay_t<Visit>, NoVisit>) {
        const glm::dvec3 p[3] = {p0, p1, p2};
        visit(chunk, t, p);
      }
      const SnappedTriangle snapped =
          SnapTriangle(p0, p1, p2, tables.snapped[tri[0]], tables.snapped[tri[1]],
                       tables.snapped[tri[2]], in.subpixel_bits, dims);
      bool yz_reached = false;  // the triangle's box holds Y or Z columns
      // One axis, known at compile time.
      auto rasterize = [&](auto along, const AxisSetup& s, BigVector<KeyedCrossing>& part) {
        constexpr int axis = decltype(along)::value;
        const uint32_t lo = pass.open ? 0 : box.lo[AxisFrame(axis)[2]];
        const uint32_t hi = pass.open ? s.n : box.hi[AxisFrame(axis)[2]];
        auto on_hit = [&](const ColumnHit& hit, bool covered) {
          if (axis != 0) {
            const uint32_t x = HitX(axis, hit);
            if (x < s.slabs.x_begin || x >= s.slabs.x_end) return;  // another range's column
          }
          if (ties != nullptr) MarkNearTies(axis, hit, covered, s.n, ties);
          if (!covered) return;
          const uint32_t k0 = FirstToggledVoxel(hit.depth, lo, hi);
          if (k0 >= hi && !keep_all) return;
          part.push_back({ColumnKey(axis, hit.i, hit.j, s.nu, s.nv) - s.key_base,
                          Crossing{k0, g << 1 | uint32_t(hit.front)}});
          if (axis != 0) ++yz_held;
        };
        // Only the near-ties need the hits' depth tolerance.
        if (ties != nullptr) {
          RasterizeColumnsAlong<axis, true>(snapped, in.subpixel_bits, on_hit);
        } else {
          RasterizeColumnsAlong<axis, false>(snapped, in.subpixel_bits, on_hit);
        }
      };
      // The axis is a constant in each case, so that MayCover's frame folds away (asked with the
      // axis at run time, its modulos were 5% of 2CylinderEngine's instructions at 256^3).
      auto along_axis = [&](auto along, size_t a) {
        constexpr int axis = decltype(along)::value;
        if ((axis != 0 && !yz) || !MayCover(snapped, axis)) return;
        yz_reached |= axis != 0;
        rasterize(along, setups[a], parts[a]);
      };
      for (size_t a = 0; a < setups.size(); ++a) {
        switch (setups[a].axis) {
          case 0: along_axis(std::integral_constant<int, 0>(), a); break;
          case 1: along_axis(std::integral_constant<int, 1>(), a); break;
          default: along_axis(std::integral_constant<int, 2>(), a); break;
        }
      }
      // The thread reports what it holds when that grew by a few thousand crossings (a part of a
      // small budget); past the budget, or once another thread found it passed, it stops
      // collecting Y and Z.
      const uint64_t held = yz_budget > 0 && yz && yz_reached ? yz_held : 0;
      if (held >= yz_reported + report_step) {
        const uint64_t total = yz_total.fetch_add(held - yz_reported) + held - yz_reported;
        yz_reported = held;
        if (total > yz_budget || over.load(std::memory_order_relaxed)) {
          yz = false;
          over = true;
        }
      }
    }
    give_back();
  };
  if (ranged) {
    const size_t ranges = sample->cuts.size() - 1;
    ParallelForChunks(ranges, unsigned(ranges), 1, [&](size_t r, size_t, size_t) {
      collect(r, sample->cuts[r], sample->cuts[r + 1]);
    });
  } else {
    ParallelForChunks(count, in.threads, 1024, collect);
  }
  if (over_budget != nullptr) *over_budget = over;
  if (stopped) return cancel.Check();
  return Status::Ok();
}

// Sorts one axis's collected crossings by column into *out.
void SortByColumn(const SweepInput& in, const AxisCollection& a, AxisCrossings* out) {
  const glm::uvec3 dims = in.grid.dims;
  const auto frame = AxisFrame(a.axis);
  const uint32_t nu = dims[frame[0]], nv = dims[frame[1]];
  const uint32_t width = a.slabs.x_end - a.slabs.x_begin;
  const size_t columns = a.axis == 0 ? size_t(nu) * nv : size_t(a.axis == 1 ? nu : nv) * width;
  out->offsets.assign(columns + 1, 0);
  size_t total = 0;
  for (const auto& part : *a.parts) {
    total += part.size();
    for (const KeyedCrossing& k : part) ++out->offsets[k.key + 1];
  }
  for (size_t c = 0; c < columns; ++c) out->offsets[c + 1] += out->offsets[c];
  out->crossings.clear();  // not copied when it grows: every element is written below
  out->crossings.resize(total);
  // offsets[c] walks from c's start to its end, which is c + 1's start; then shift back.
  for (const auto& part : *a.parts)
    for (const KeyedCrossing& k : part) out->crossings[out->offsets[k.key]++] = k.crossing;
  for (size_t c = columns; c > 0; --c) out->offsets[c] = out->offsets[c - 1];
  out->offsets[0] = 0;
}

// One axis's crossings of `slabs` (X: every column), sorted by column, through `parts`.
template <typename Visit = NoVisit>
Status CollectCrossings(const SweepInput& in, const JobTables& tables, int axis, bool split_open,
                        const uint32_t* triangles, size_t count, SlabRange slabs,
                        const CancelToken& cancel, KeyedParts* parts, AxisCrossings* out,
                        Visit&& visit = Visit()) {
  const std::vector<AxisCollection> axes{{axis, slabs, parts}};
  RETURN_IF_ERROR(RasterizeCrossings(in, tables, split_open, triangles, count, axes, 0, nullptr,
                                     cancel, nullptr, visit));
  SortByColumn(in, axes[0], out);
  return Status::Ok();
}

// Splits slabs into runs whose Y and Z crossings number about a budget at most: each
// triangle's projected areas on the Y and Z planes, spread evenly over the slabs of its span
// (TriangleSlabs). Add sees every triangle once, from any thread, chunk < threads (so it can
// ride along another pass over the triangles); then Runs cuts them.
class SlabPlanner {
 public:
  explicit SlabPlanner(const SweepInput& in)
      : nx_(in.grid.dims.x), parts_(std::max(1u, in.threads)), spans(in.mesh->triangles.size()) {}

  void Add(size_t chunk, size_t t, const glm::dvec3 (&p)[3]) {
    std::vector<double>& part = parts_[chunk];
    if (part.empty()) part.assign(size_t(nx_) + 1, 0.0);
    const SlabRange span = TriangleSlabs(p, nx_);
    spans[t] = span;
    if (span.x_begin >= span.x_end) return;
    const double columns = ExpectedColumns(p, 1) + ExpectedColumns(p, 2);
    const double per_slab = columns / double(span.x_end - span.x_begin);
    part[span.x_begin] += per_slab;
    part[span.x_end] -= per_slab;
  }

  // The runs of `range` (one when the whole range fits, or when budget is 0).
  std::vector<SlabRange> Runs(SlabRange range, uint64_t budget) const {
    std::vector<double> density(size_t(nx_) + 1, 0.0);
    for (const std::vector<double>& part : parts_)
      for (size_t x = 0; x < part.size(); ++x) density[x] += part[x];
    std::vector<SlabRange> ranges;
    double running = 0.0, held = 0.0;
    uint32_t begin = range.x_begin;
    for (uint32_t x = 0; x < range.x_end; ++x) {
      running += density[x];
      if (x < range.x_begin) continue;
      if (budget > 0 && x > begin && held + running > double(budget)) {
        ranges.push_back({begin, x});
        begin = x;
        held = 0.0;
      }
      held += running;
    }
    if (begin < range.x_end) ranges.push_back({begin, range.x_end});
    return ranges;
  }

 private:
  uint32_t nx_;
  std::vector<std::vector<double>> parts_;  // per chunk: density steps over the slabs

 public:
  std::vector<SlabRange> spans;  // per triangle: the slabs it may reach
};

// Toggles to parity along a row: a running XOR over its bits; words without toggles take the
// carry as they are (most of a row is inside or outside).
void PrefixXorRow(uint64_t* row, size_t rw) {
  uint64_t carry = 0;
  for (size_t w = 0; w < rw; ++w) {
    uint64_t v = row[w];
    if (v == 0) {
      row[w] = carry;
      continue;
    }
    v ^= v << 1; v ^= v << 2; v ^= v << 4; v ^= v << 8; v ^= v << 16; v ^= v << 32;
    v ^= carry;
    carry = (v >> 63) ? ~uint64_t(0) : 0;
    row[w] = v;
  }
}

// Resolves one column's crossings into toggle positions of its axis's signals: solid = OR of
// the passes' parities (an open pass split by sign contributes its parity only where its
// crossing total is even); where an open pass's total is odd the column leaks and the pass
// contributes its winding estimate (gpu/vote.h, AccumulateOpenPass) to full / half.
class ColumnResolver {
 public:
  ColumnResolver(const PassPlan& plan, const JobTables& tables, int axis, uint32_t n, bool split_open,
                 SweepInput::ColumnRows rows = SweepInput::ColumnRows::kAuto)
      : plan_(plan), tables_(tables), axis_(axis), n_(n), split_open_(split_open), rows_mode_(rows),
        slot_of_pass_(plan.passes.size(), kNoSlot) {}

  // Whether Resolve would say the column leaks: some split (open) pass crosses it an odd number
  // of times.
  bool Leaks(const Crossing* begin, const Crossing* end) {
    if (!split_open_) return false;
    passes_.clear();
    for (const Crossing* c = begin; c != end; ++c) {
      const uint32_t pass = tables_.pass_of_group[c->group_front >> 1];
      if (plan_.passes[pass].open) passes_.push_back(pass);
    }
    std::sort(passes_.begin(), passes_.end());
    for (size_t i = 0; i < passes_.size();) {
      size_t j = i;
      while (j < passes_.size() && passes_[j] == passes_[i]) ++j;
      if ((j - i) & 1) return true;
      i = j;
    }
    return false;
  }

  // Calls toggle(k, mask) for each position k < n where signals change (mask: kSolid, kFull,
  // kHalf bits), and returns whether the column leaks.
  template <typename Toggle>
  bool Resolve(const Crossing* begin, const Crossing* end, Toggle&& toggle) {
    if (begin == end) return false;
    for (const Slot& s : slots_) slot_of_pass_[s.pass] = kNoSlot;
    slots_.clear();
    events_.clear();
    for (const Crossing* c = begin; c != end; ++c) {
      const uint32_t g = c->group_front >> 1;
      const bool front = c->group_front & 1;
      const uint32_t pass = tables_.pass_of_group[g];
      const bool open = plan_.passes[pass].open;
      const uint32_t slot = SlotOf(pass, open && split_open_);
      if (slots_[slot].split) {
        (front ? slots_[slot].total_exits : slots_[slot].total_entries) ^= 1;
        if (c->k0 < n_) events_.push_back(MakeEvent(c->k0, slot, front ? kExit : kEntry));
        continue;
      }
      const uint32_t hi = open ? n_ : plan_.boxes[g].hi[AxisFrame(axis_)[2]];
      events_.push_back(MakeEvent(c->k0, slot, kParity));
      if (hi < n_) events_.push_back(MakeEvent(hi, slot, kParity));
    }
    bool leaks = false;
    for (const Slot& s : slots_) leaks |= s.split && (s.total_exits ^ s.total_entries);
    // One pass whose parity is the solid (not split, or split but not leaking here): the
    // signal toggles are the crossings' own, in any order.
    if (slots_.size() == 1 && !leaks) {
      for (const Event e : events_) toggle(EventK(e), kSolid);
      return false;
    }
    // A column of more than a few events whose slots' bit rows span few words for them is
    // resolved on those rows: sorting its events was a third of the columns' resolution on
    // 2CylinderEngine at 256^3. A few events sort faster than rows are made (bun_zipper's
    // leaking columns).
    const bool always_rows = rows_mode_ == SweepInput::ColumnRows::kAlways;
    if (always_rows ? !events_.empty()
                    : rows_mode_ == SweepInput::ColumnRows::kAuto && events_.size() > kRowMinEvents) {
      uint32_t k_min = EventK(events_[0]), k_max = k_min;
      for (const Event e : events_) {
        k_min = std::min(k_min, EventK(e));
        k_max = std::max(k_max, EventK(e));
      }
      const uint32_t first_word = k_min >> 6, words = (k_max >> 6) - first_word + 1;
      if (always_rows || slots_.size() * words <= kRowWordsPerEvent * events_.size()) {
        WalkRows(first_word, words, toggle);
        return leaks;
      }
    }
    // Events at one position may come in any order (the walk applies them all before it reads
    // the signals), so the slot and kind may sort with them: plain integers sort fastest (the
    // sort was a quarter of 2CylinderEngine's X columns as 12-byte records by k).
    std::sort(events_.begin(), events_.end());
    if (slots_.size() > kCountedSlots) {
      Walk<true>(toggle);
    } else {
      Walk<false>(toggle);
    }
    return leaks;
  }

 private:
  struct Slot {
    uint32_t pass;
    bool split;
    uint8_t parity = 0, exits = 0, entries = 0, total_exits = 0, total_entries = 0;
  };
  // An event: position k (high half), slot, and kind (low two bits).
  using Event = uint64_t;
  enum Kind : uint32_t { kParity = 0, kExit = 1, kEntry = 2 };
  static Event MakeEvent(uint32_t k, uint32_t slot, Kind kind) {
    return uint64_t(k) << 32 | uint64_t(slot) << 2 | kind;
  }
  static uint32_t EventK(Event e) { return uint32_t(e >> 32); }

  // A pass's slot from a table rather than a search of the slots: a column of 2CylinderEngine
  // meets up to 26 passes.
  uint32_t SlotOf(uint32_t pass, bool split) {
    uint32_t& slot = slot_of_pass_[pass];
    if (slot == kNoSlot) {
      slot = uint32_t(slots_.size());
      slots_.push_back(Slot{pass, split});
    }
    return slot;
  }

  // Walks the sorted events, calling toggle where the signals change. kCounted: the slots giving
  // each signal are counted as events change them, so that a column crossed by many passes
  // costs its events, not its events times its passes (2CylinderEngine at 1024^3: 152-155 ->
  // 144-147 ms); with a few slots the signals are read off them, which is cheaper than keeping
  // counts (bun_zipper's leaking columns have one slot; counting them made its vote stage
  // 35 -> 37.5 ms at 1024^3).
  static constexpr size_t kCountedSlots = 2;
  template <bool kCounted, typename Toggle>
  void Walk(Toggle& toggle) {
    std::array<int, 3> counts{0, 0, 0};  // kCounted: per signal (kSolid, kFull, kHalf)
    auto count = [&](uint8_t signals, int delta) {
      for (int b = 0; b < 3; ++b)
        if (signals & (1 << b)) counts[b] += delta;
    };
    if constexpr (kCounted)
      for (const Slot& s : slots_) count(SlotSignals(s), 1);
    auto apply = [&](Event e) {
      Slot& s = slots_[uint32_t(e) >> 2];
      [[maybe_unused]] const uint8_t before = kCounted ? SlotSignals(s) : 0;
      const uint32_t kind = uint32_t(e) & 3;
      if (kind == kParity) s.parity ^= 1;
      else if (kind == kExit) s.exits ^= 1;
      else s.entries ^= 1;
      if constexpr (kCounted) {
        const uint8_t after = SlotSignals(s);
        if (after != before) {
          count(before, -1);
          count(after, 1);
        }
      }
    };
    auto signals = [&] {
      if constexpr (kCounted)
        return uint8_t((counts[0] > 0 ? kSolid : 0) | (counts[1] > 0 ? kFull : 0) |
                       (counts[2] > 0 ? kHalf : 0));
      uint8_t out = 0;
      for (const Slot& s : slots_) out |= SlotSignals(s);
      return out;
    };
    uint8_t previous = 0;
    size_t e = 0;
    uint32_t k = 0;
    while (true) {
      while (e < events_.size() && EventK(events_[e]) == k) apply(events_[e++]);
      const uint8_t now = signals();
      if (now != previous) toggle(k, uint8_t(now ^ previous));
      previous = now;
      if (e == events_.size()) break;
      k = EventK(events_[e]);
    }
  }

  // Walk's toggles made from bit rows over words [first_word, first_word + words) of the
  // column, which hold every event: each slot's parities (exits and entries apart when split)
  // as toggles XORed in and then a running XOR, its signals 64 positions at a time
  // (SlotSignalWords), their OR over the slots, and a toggle wherever that OR changes.
  // Rows for more than kRowMinEvents events while slots x words <= kRowWordsPerEvent x events.
  static constexpr size_t kRowMinEvents = 6, kRowWordsPerEvent = 2;
  template <typename Toggle>
  void WalkRows(uint32_t first_word, uint32_t words, Toggle& toggle) {
    const size_t slots = slots_.size();
    rows_.assign((2 * slots + 3) * words, 0);
    uint64_t* parity = rows_.data();  // slot s: its parity or exits row at 2s, entries at 2s + 1
    for (const Event e : events_) {
      const uint32_t k = EventK(e), slot = uint32_t(e) >> 2;
      const bool entry = (uint32_t(e) & 3) == kEntry;
      parity[(2 * slot + entry) * words + (k >> 6) - first_word] ^= uint64_t(1) << (k & 63);
    }
    uint64_t* signal[3] = {parity + 2 * slots * words, parity + (2 * slots + 1) * words,
                           parity + (2 * slots + 2) * words};  // solid, full, half
    uint64_t head[3] = {0, 0, 0};  // the signals before the first event: every parity 0
    for (size_t s = 0; s < slots; ++s) {
      uint64_t* p = parity + 2 * s * words;
      uint64_t* q = p + words;
      PrefixXorRow(p, words);
      if (slots_[s].split) PrefixXorRow(q, words);
      for (uint32_t w = 0; w < words; ++w)
        SlotSignalWords(slots_[s], p[w], q[w], &signal[0][w], &signal[1][w], &signal[2][w]);
      SlotSignalWords(slots_[s], 0, 0, &head[0], &head[1], &head[2]);
    }
    constexpr uint8_t kBits[3] = {kSolid, kFull, kHalf};
    // The signals below position 64 first_word: Walk's first toggle, at 0.
    uint64_t carry[3] = {0, 0, 0};
    if (first_word > 0) {
      uint8_t mask = 0;
      for (int i = 0; i < 3; ++i) {
        carry[i] = head[i] & 1;
        if (carry[i]) mask |= kBits[i];
      }
      if (mask) toggle(0, mask);
    }
    for (uint32_t w = 0; w < words; ++w) {
      uint64_t change[3];
      for (int i = 0; i < 3; ++i) {
        const uint64_t v = signal[i][w];
        change[i] = v ^ ((v << 1) | carry[i]);
        carry[i] = v >> 63;
      }
      for (uint64_t any = change[0] | change[1] | change[2]; any != 0; any &= any - 1) {
        const int b = std::countr_zero(any);
        uint8_t mask = 0;
        for (int i = 0; i < 3; ++i)
          if ((change[i] >> b) & 1) mask |= kBits[i];
        toggle(64 * (first_word + w) + uint32_t(b), mask);
      }
    }
  }

  // SlotSignals for 64 positions at once, ORed into solid, full and half: p the slot's parity
  // bits (its exits' when split), q its entries'.
  static void SlotSignalWords(const Slot& s, uint64_t p, uint64_t q, uint64_t* solid,
                              uint64_t* full, uint64_t* half) {
    if (!s.split) {
      *solid |= p;
      return;
    }
    if (!(s.total_exits ^ s.total_entries)) {
      *solid |= p ^ q;
      return;
    }
    // before = entries - exits, after = (total exits ^ exits) - (total entries ^ entries).
    const uint64_t after_exits = (s.total_exits ? ~uint64_t(0) : 0) ^ p;
    const uint64_t after_entries = (s.total_entries ? ~uint64_t(0) : 0) ^ q;
    const uint64_t before_one = q & ~p, before_zero = ~(p ^ q);
    const uint64_t after_one = after_exits & ~after_entries;
    const uint64_t after_zero = ~(after_exits ^ after_entries);
    *full |= before_one & after_one;
    *half |= (before_one & after_zero) | (before_zero & after_one);
  }

  // What one slot contributes at the current position.
  static uint8_t SlotSignals(const Slot& s) {
    if (!s.split) return s.parity ? kSolid : 0;
    if (!(s.total_exits ^ s.total_entries)) return (s.exits ^ s.entries) ? kSolid : 0;
    // Parities taken as counts: before = entries - exits, after = exits - entries.
    const int before = int(s.entries) - int(s.exits);
    const int after = int(s.total_exits ^ s.exits) - int(s.total_entries ^ s.entries);
    uint8_t out = 0;
    if (before == 1 && after == 1) out |= kFull;
    if ((before == 1 && after == 0) || (before == 0 && after == 1)) out |= kHalf;
    return out;
  }

  const PassPlan& plan_;
  const JobTables& tables_;
  const int axis_;
  const uint32_t n_;
  const bool split_open_;
  const SweepInput::ColumnRows rows_mode_;
  static constexpr uint32_t kNoSlot = ~uint32_t(0);
  std::vector<Slot> slots_;
  std::vector<uint32_t> slot_of_pass_;  // kNoSlot for the passes the column has not met
  std::vector<Event> events_;
  std::vector<uint64_t> rows_;  // WalkRows' bit rows
  std::vector<uint32_t> passes_;
};


void ToggleBit(uint64_t* row, uint32_t bit) { row[bit >> 6] ^= uint64_t(1) << (bit & 63); }

// Per-thread planes of one x slab: rows z of row_words words (bits y), one per axis and signal
// (solid, full, half). Between slabs every plane is all zero again.
struct SlabPlanes {
  SlabPlanes(uint32_t nz, size_t rw) : rw(rw) {
    for (auto& signals : planes)
      for (auto& plane : signals) plane.assign(size_t(nz) * rw, 0);
    for (auto& touched : y_touched) touched.assign(nz, 0);
    y_leak_rows.assign(nz, 0);
    z_leak_bits.assign(rw, 0);
  }
  uint64_t* Row(int axis, int signal, uint32_t z) { return &planes[axis][signal][size_t(z) * rw]; }
  size_t rw;
  std::array<std::array<std::vector<uint64_t>, 3>, 3> planes;  // [axis][solid, full, half]
  std::array<std::vector<uint8_t>, 3> y_touched;  // per signal: Y row z has toggles
  std::array<uint32_t, 3> z_first{};              // per signal: first Z row with toggles
  std::vector<uint8_t> y_leak_rows;   // Y column (x, z) leaks
  std::vector<uint64_t> z_leak_bits;  // Z column (x, y) leaks: bit y
  bool z_leaks = false;
};

int SignalIndex(uint8_t bit) { return bit == kSolid ? 0 : bit == kFull ? 1 : 2; }

// X toggles (at slab k, row z, bit y), sorted by slab. A toggle names its bit in a plane of rows
// z (bit 64 rw z + y), so that the sweep's threads, which each apply the toggles of every slab
// up to theirs, do not divide to find it.
struct XToggles {
  std::vector<uint32_t> offsets;  // per slab
  BigVector<std::pair<uint32_t, uint8_t>> toggles;  // (bit 64 rw z + y, signal mask)
  std::vector<BigVector<std::pair<uint32_t, std::pair<uint32_t, uint8_t>>>> parts;  // per thread
};

}  // namespace

struct SweepWorkspace::Buffers {
  std::array<AxisCrossings, 3> axes;
  // Per axis when the three are collected together; otherwise [0] holds one axis's at a time.
  std::array<KeyedParts, 3> keyed_parts;
  XToggles x_toggles;
  std::vector<uint64_t> x_leak;
  uint64_t peak = 0;  // the most the buffers held during the last job

  uint64_t Bytes() const;
  void NotePeak() { peak = std::max(peak, Bytes()); }
};

SweepWorkspace::SweepWorkspace() : buffers(std::make_unique<Buffers>()) {}
SweepWorkspace::~SweepWorkspace() = default;

namespace {
template <typename Vector>
uint64_t CapacityBytes(const Vector& v) {
  return uint64_t(v.capacity()) * sizeof(typename Vector::value_type);
}

template <typename Vector>
void Release(Vector* v) {
  Vector().swap(*v);
}
}  // namespace

uint64_t SweepWorkspace::Buffers::Bytes() const {
  uint64_t total = CapacityBytes(x_leak) + CapacityBytes(x_toggles.offsets) +
                   CapacityBytes(x_toggles.toggles);
  for (const auto& part : x_toggles.parts) total += CapacityBytes(part);
  for (const KeyedParts& parts : keyed_parts)
    for (const auto& part : parts) total += CapacityBytes(part);
  for (const AxisCrossings& axis : axes)
    total += CapacityBytes(axis.offsets) + CapacityBytes(axis.crossings);
  return total;
}

uint64_t SweepWorkspace::bytes() const { return buffers->Bytes(); }
uint64_t SweepWorkspace::peak_bytes() const { return buffers->peak; }

void SweepWorkspace::Trim(uint64_t keep_bytes) {
  if (bytes() > keep_bytes) {
    const uint64_t peak = buffers->peak;
    buffers = std::make_unique<Buffers>();
    buffers->peak = peak;
  }
}

namespace {

// What one sweep thread keeps from slab to slab: its slab planes, its output rows, and the X
// signals at the slab it reached (X toggles are applied in x order, once per thread).
struct SweepThreadState {
  SweepThreadState(const glm::uvec3& d, size_t rw, int signals)
      : slab(d.z, rw), out_rows(size_t(d.z) * rw) {
    for (int s = 0; s < signals; ++s) x_state[s].assign(size_t(d.z) * rw, 0);
  }
  SlabPlanes slab;
  std::array<std::vector<uint64_t>, 3> x_state;
  std::vector<uint64_t> out_rows;
  uint32_t x_next = 0;  // the X toggles of slabs below x_next are in x_state
  uint32_t slabs_done = 0;
  std::unique_ptr<ColumnResolver> y_resolver, z_resolver;
};

// Resolves the X columns into toggles sorted by slab, and the X leak plane. `release` frees
// the X crossings as soon as the toggles no longer need them (large jobs).
void ResolveXColumns(const SweepInput& in, const JobTables& tables, bool split_open, bool release,
                     SweepWorkspace::Buffers* buffers) {
  const glm::uvec3 d = in.grid.dims;
  const size_t rw = (size_t(d.y) + 63) / 64;
  AxisCrossings& x_axis = buffers->axes[0];
  XToggles& x_toggles = buffers->x_toggles;
  auto& parts = x_toggles.parts;
  parts.resize(std::max(1u, in.threads));
  for (auto& part : parts) part.clear();
  // Chunks of whole z rows, so that no two threads write one word of x_leak.
  ParallelForChunks(d.z, in.threads, 16, [&](size_t chunk, size_t zb, size_t ze) {
    ColumnResolver resolver(*in.plan, tables, 0, d.x, split_open, in.column_rows);
    // On the thread's stack while it grows (the threads' vectors share cache lines).
    std::remove_reference_t<decltype(parts[chunk])> part;
    part.swap(parts[chunk]);
    // At most two toggles a crossing (its own and its group's box end): reserved, not grown.
    const size_t room = 2 * size_t(x_axis.offsets[ze * d.y] - x_axis.offsets[zb * d.y]) + 1024;
    ClaimRoom(&part, room);
    part.reserve(room);
    for (uint32_t z = uint32_t(zb); z < ze; ++z)
      for (uint32_t y = 0; y < d.y; ++y) {
        const uint32_t key = y + d.y * z;
        const uint32_t bit = uint32_t(size_t(z) * rw * 64 + y);  // in a plane of rows z
        const Crossing* c = x_axis.crossings.data();
        const bool leaks = resolver.Resolve(
            c + x_axis.offsets[key], c + x_axis.offsets[key + 1],
            [&](uint32_t k, uint8_t mask) { part.push_back({k, {bit, mask}}); });
        if (leaks) buffers->x_leak[size_t(z) * rw + (y >> 6)] |= uint64_t(1) << (y & 63);
      }
    part.swap(parts[chunk]);
  });
  buffers->NotePeak();
  if (release) {
    Release(&x_axis.crossings);
    Release(&x_axis.offsets);
  }
  x_toggles.offsets.assign(size_t(d.x) + 1, 0);
  size_t total = 0;
  for (const auto& part : parts) {
    total += part.size();
    for (const auto& t : part) ++x_toggles.offsets[t.first + 1];
  }
  for (uint32_t x = 0; x < d.x; ++x) x_toggles.offsets[x + 1] += x_toggles.offsets[x];
  x_toggles.toggles.resize(total);
  for (const auto& part : parts)
    for (const auto& t : part) x_toggles.toggles[x_toggles.offsets[t.first]++] = t.second;
  for (uint32_t x = d.x; x > 0; --x) x_toggles.offsets[x] = x_toggles.offsets[x - 1];
  x_toggles.offsets[0] = 0;
  buffers->NotePeak();
  if (release)
    for (auto& part : parts) Release(&part);
}

// The winding vote's word: the leak-aware vote's bits `leak_aware` outside `uncertain`, the
// refiner's `decided` inside it, each decided bit that disagrees with the leak-aware vote
// evaluated (word w of row (x, z)).
uint64_t WindingWord(const WindingRefiner& refiner, uint32_t x, uint32_t z, uint32_t w,
                     uint64_t leak_aware, uint64_t decided, uint64_t uncertain) {
  for (uint64_t differ = (leak_aware ^ decided) & uncertain; differ != 0; differ &= differ - 1) {
    const uint32_t bit = uint32_t(std::countr_zero(differ));
    const uint64_t m = uint64_t(1) << bit;
    decided = refiner.Inside(x, w * 64 + bit, z) ? decided | m : decided & ~m;
  }
  return (leak_aware & ~uncertain) | (decided & uncertain);
}

// refiner.Decide over `slabs` on the input's threads, each taking whole cells (no corner plane
// evaluated twice); `y_axis` holds the Y columns of slabs from `y_base` on, keyed as
// CollectCrossings keys them; the rows of `uncertain` and `decided` start at slabs.x_begin.
void DecideSlabs(const SweepInput& in, const WindingRefiner& refiner, const AxisCrossings& y_axis,
                 uint32_t y_base, SlabRange slabs, const uint64_t* uncertain, uint64_t* decided) {
  const glm::uvec3 d = in.grid.dims;
  const YColumnCrossings columns = [&](uint32_t x, uint32_t z, std::vector<ColumnCrossing>* out) {
    const uint32_t key = z + d.z * (x - y_base);
    for (uint32_t i = y_axis.offsets[key]; i < y_axis.offsets[key + 1]; ++i) {
      const Crossing& c = y_axis.crossings[i];
      out->push_back({c.k0, (c.group_front & 1) ? -1 : 1});
    }
  };
  const size_t row_stride = size_t(d.z) * ((size_t(d.y) + 63) / 64);
  const unsigned threads = std::max(1u, in.threads);
  ParallelForChunks(threads, threads, 1, [&](size_t part, size_t, size_t) {
    const auto [xb, xe] = refiner.CellRange(slabs.x_begin, slabs.x_end, part, threads);
    if (xb >= xe) return;
    const size_t at = size_t(xb - slabs.x_begin) * row_stride;
    refiner.Decide(xb, xe, uncertain + at, columns, decided + at);
  });
}

// Winding: for the slabs of `run`, the voxels in a leaking column of any axis (X: the X leak
// plane; Y and Z: the run's columns, with the leak test the sweep's resolvers make) into
// *uncertain, and the winding number's verdict on them into *decided (rows (x - run.x_begin) *
// nz + z). Makes the refiner the first time a run has such voxels. *any: whether it had.
Status DecideLeakingVoxels(const SweepInput& in, const JobTables& tables, SlabRange run,
                           SlabRange y_slabs, const SweepWorkspace::Buffers& buffers,
                           const CancelToken& cancel, std::unique_ptr<WindingRefiner>* refiner,
                           std::vector<uint64_t>* uncertain, std::vector<uint64_t>* decided,
                           bool* any) {
  const glm::uvec3 d = in.grid.dims;
  const size_t rw = (size_t(d.y) + 63) / 64;
  const uint64_t last_mask = d.y % 64 == 0 ? ~uint64_t(0) : (uint64_t(1) << (d.y % 64)) - 1;
  const uint32_t width = run.x_end - run.x_begin;
  uncertain->assign(size_t(width) * d.z * rw, 0);
  const AxisCrossings& y_axis = buffers.axes[1];
  const AxisCrossings& z_axis = buffers.axes[2];
  std::atomic<bool> found{false};
  ParallelForChunks(width, in.threads, 4, [&](size_t, size_t xb, size_t xe) {
    ColumnResolver y_leaks(*in.plan, tables, 1, d.y, true), z_leaks(*in.plan, tables, 2, d.z, true);
    std::vector<uint64_t> z_bits(rw);
    bool local = false;
    for (uint32_t x = run.x_begin + uint32_t(xb); x < run.x_begin + xe; ++x) {
      std::fill(z_bits.begin(), z_bits.end(), 0);
      const Crossing* zc = z_axis.crossings.data();
      for (uint32_t y = 0; y < d.y; ++y) {
        const uint32_t key = y + d.y * (x - run.x_begin);
        if (z_leaks.Leaks(zc + z_axis.offsets[key], zc + z_axis.offsets[key + 1]))
          z_bits[y >> 6] |= uint64_t(1) << (y & 63);
      }
      const Crossing* yc = y_axis.crossings.data();
      for (uint32_t z = 0; z < d.z; ++z) {
        const uint32_t key = z + d.z * (x - y_slabs.x_begin);
        const bool y_leak = y_leaks.Leaks(yc + y_axis.offsets[key], yc + y_axis.offsets[key + 1]);
        uint64_t* row = &(*uncertain)[(size_t(x - run.x_begin) * d.z + z) * rw];
        const uint64_t* x_leak = &buffers.x_leak[size_t(z) * rw];
        uint64_t seen = 0;
        for (size_t w = 0; w < rw; ++w) {
          row[w] = x_leak[w] | z_bits[w] | (y_leak ? ~uint64_t(0) : 0);
          if (w + 1 == rw) row[w] &= last_mask;
          seen |= row[w];
        }
        local |= seen != 0;
      }
    }
    if (local) found = true;
  });
  *any = found;
  if (!*any) return Status::Ok();
  RETURN_IF_ERROR(cancel.Check());
  if (!*refiner) {
    ASSIGN_OR_RETURN(*refiner, WindingRefiner::Create(*in.mesh, *in.positions, d, in.grid.offset,
                                                      in.winding_options));
  }
  decided->assign(uncertain->size(), 0);
  DecideSlabs(in, **refiner, y_axis, y_slabs.x_begin, run, uncertain->data(), decided->data());
  return cancel.Check();
}

// The early crossings' input triangles named by their groups, as RasterizeCrossings names them
// for the prepared mesh: a dropped triangle's crossings go, a closed pass's are clipped to its
// group's box along the axis, and those that then toggle nothing go unless their pass is open
// and split (its totals count every crossing). Each thread its own parts.
void AdoptEarlyCrossings(const SweepInput& in, const JobTables& tables, bool split_open,
                         std::array<KeyedParts, 3>* keyed_parts) {
  const std::vector<uint32_t>& source = in.mesh->source_group;
  const PassPlan& plan = *in.plan;
  const unsigned threads = unsigned((*keyed_parts)[0].size());
  ParallelForChunks(threads, threads, 1, [&](size_t thread, size_t, size_t) {
    for (int axis = 0; axis < 3; ++axis) {
      const int w = AxisFrame(axis)[2];
      const uint32_t n = in.grid.dims[w];
      BigVector<KeyedCrossing>& part = (*keyed_parts)[axis][thread];
      size_t kept = 0;
      for (const KeyedCrossing& k : part) {
        const uint32_t g = source[k.crossing.group_front >> 1];
        if (g == PreparedMesh::kDropped) continue;
        const Pass& pass = plan.passes[tables.pass_of_group[g]];
        const uint32_t lo = pass.open ? 0 : plan.boxes[g].lo[w];
        const uint32_t hi = pass.open ? n : plan.boxes[g].hi[w];
        const uint32_t k0 = std::clamp(k.crossing.k0, lo, hi);
        if (k0 >= hi && !(pass.open && split_open)) continue;
        part[kept++] = {k.key, Crossing{k0, g << 1 | (k.crossing.group_front & 1)}};
      }
      part.resize(kept);
    }
  });
}

}  // namespace

struct EarlyCrossings::State {
  const Mesh& mesh;
  Grid grid;  // the caller's
  bool crop_to_mesh;
  int subpixel_bits;
  bool float_positions;
  unsigned threads;
  uint64_t yz_budget;
  SweepWorkspace::Buffers* buffers;

  Grid job_grid;  // the window's
  VoxelBox window;
  std::vector<glm::dvec3> positions;  // the input's, in the window's grid units
  std::vector<glm::i64vec3> snapped;
  std::vector<uint8_t> finite;
  std::atomic<bool> ready{false};      // the tables above are made
  std::atomic<bool> stopped{false};    // no crossing is to be used
  std::atomic<bool> confirmed{false};  // by thread 0, after the preparation
  std::atomic<size_t> next_block{0};
  std::atomic<uint64_t> yz_crossings{0};
  double joined_ms = 0.0;

  void MakeTables();
  void CollectBlocks(unsigned thread, const CancelToken& cancel);
};

EarlyCrossings::EarlyCrossings(const Mesh& mesh, const Grid& grid, bool crop_to_mesh,
                               int subpixel_bits, bool float_positions, unsigned threads,
                               uint64_t yz_budget, SweepWorkspace* workspace)
    : state_(new State{mesh, grid, crop_to_mesh, subpixel_bits, float_positions,
                       std::max(2u, threads), yz_budget, workspace->buffers.get()}) {}
EarlyCrossings::~EarlyCrossings() = default;

unsigned EarlyCrossings::threads() const { return state_->threads; }
bool EarlyCrossings::usable() const { return state_->confirmed && !state_->stopped; }
double EarlyCrossings::joined_ms() const { return state_->joined_ms; }

bool EarlyCrossings::Confirm(const VoxelBox* window) {
  State& s = *state_;
  s.ready.wait(false, std::memory_order_acquire);
  const bool same = window != nullptr && window->lo == s.window.lo && window->hi == s.window.hi;
  if (!same) s.stopped = true;
  s.confirmed = same;
  return same;
}

void EarlyCrossings::Collect(unsigned thread, const CancelToken& cancel) {
  State& s = *state_;
  if (thread == 1) {
    s.MakeTables();
  } else {
    s.ready.wait(false, std::memory_order_acquire);
  }
  const Clock::time_point start = Clock::now();
  if (!s.stopped) s.CollectBlocks(thread, cancel);
  if (thread == 0) s.joined_ms = MsSince(start);
}

// The window of the input's finite positions (the prepared mesh's, unless a position only
// dropped triangles use lies outside it: Confirm then says no), and every position in its grid
// units and snapped, as the backend and the sweep make them for the prepared mesh.
void EarlyCrossings::State::MakeTables() {
  const size_t n = mesh.positions.size();
  finite.resize(n);
  Box3 bounds;
  for (size_t v = 0; v < n; ++v) {
    const glm::vec3 p = mesh.positions[v];
    finite[v] = std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
    if (finite[v]) bounds.Extend(glm::dvec3(p));
  }
  window = crop_to_mesh ? JobWindow(bounds, grid) : VoxelBox{glm::uvec3(0), grid.dims};
  job_grid = grid;
  job_grid.offset += window.lo;
  job_grid.dims = window.hi - window.lo;
  if (job_grid.VoxelCount() == 0) stopped = true;
  if (!stopped) {
    positions.resize(n);
    snapped.resize(n);
    for (size_t v = 0; v < n; ++v) {
      if (!finite[v]) continue;
      glm::dvec3 g = job_grid.ToGrid(glm::dvec3(mesh.positions[v]));
      if (float_positions) g = glm::dvec3(glm::vec3(g));
      positions[v] = g;
      snapped[v] = SnapCorner(g, subpixel_bits);
    }
    // A job whose sample expects its Y and Z crossings past the budget is swept in runs, as the
    // sweep decides for it: collecting them here would only be dropped.
    const SampledJob sample = SampleJob(mesh.triangles, positions, threads, &finite);
    if (yz_budget > 0 && sample.crossings[1] + sample.crossings[2] > kTogetherShare * double(yz_budget))
      stopped = true;
    // A cold part gets the room its share of the sample's expectation needs (the threads but 0
    // collect most), not growth by doubling.
    for (int axis = 0; axis < 3 && !stopped; ++axis) {
      KeyedParts& parts = buffers->keyed_parts[axis];
      parts.resize(threads);
      for (unsigned t = 0; t < threads; ++t) {
        parts[t].clear();
        const double share = t == 0 ? 0.5 / double(threads) : 1.0 / double(threads - 1);
        parts[t].reserve(size_t(sample.crossings[axis] * 1.25 * std::min(1.0, share)) + 1024);
      }
    }
  }
  ready.store(true, std::memory_order_release);
  ready.notify_all();
}

// Blocks of input triangles taken in turn until none is left, each triangle's covered columns
// on every axis, unclipped (FirstToggledVoxel over the whole column) and named by the triangle.
void EarlyCrossings::State::CollectBlocks(unsigned thread, const CancelToken& cancel) {
  constexpr size_t kBlock = 2048;
  const glm::uvec3 dims = job_grid.dims;
  const size_t vertex_count = positions.size();
  // On the thread's stack while they grow: the threads' vectors lie side by side.
  std::array<BigVector<KeyedCrossing>, 3> parts;
  for (int a = 0; a < 3; ++a) parts[a].swap(buffers->keyed_parts[a][thread]);
  for (size_t block = next_block++; block * kBlock < mesh.triangles.size() && !stopped;
       block = next_block++) {
    if (!cancel.Check().ok()) {
      stopped = true;
      break;
    }
    const size_t end = std::min(mesh.triangles.size(), (block + 1) * kBlock);
    uint64_t yz = 0;
    for (size_t t = block * kBlock; t < end; ++t) {
      const glm::uvec3 tri = mesh.triangles[t];
      if (tri.x >= vertex_count || tri.y >= vertex_count || tri.z >= vertex_count ||
          !finite[tri.x] || !finite[tri.y] || !finite[tri.z])
        continue;
      const SnappedTriangle snapped_triangle =
          SnapTriangle(positions[tri.x], positions[tri.y], positions[tri.z], snapped[tri.x],
                       snapped[tri.y], snapped[tri.z], subpixel_bits, dims);
      auto rasterize = [&](auto along) {
        constexpr int axis = decltype(along)::value;
        if (!MayCover(snapped_triangle, axis)) return;
        constexpr auto frame = AxisFrame(axis);
        const uint32_t nu = dims[frame[0]], nv = dims[frame[1]], n = dims[frame[2]];
        RasterizeColumnsAlong<axis, false>(snapped_triangle, subpixel_bits, [&](const ColumnHit& hit, bool) {
          parts[axis].push_back({ColumnKey(axis, hit.i, hit.j, nu, nv),
                                 Crossing{FirstToggledVoxel(hit.depth, 0, n),
                                          uint32_t(t) << 1 | uint32_t(hit.front)}});
          if (axis != 0) ++yz;
        });
      };
      rasterize(std::integral_constant<int, 0>());
      rasterize(std::integral_constant<int, 1>());
      rasterize(std::integral_constant<int, 2>());
    }
    if (yz_budget > 0 && yz_crossings.fetch_add(yz) + yz > yz_budget) stopped = true;
  }
  for (int a = 0; a < 3; ++a) parts[a].swap(buffers->keyed_parts[a][thread]);
}

Status SweepSolid(const SweepInput& in, const SweepSpec& spec, const CancelToken& cancel,
                  SweepWorkspace* workspace, const SolidRowSink& sink, SweepTimes* times) {
  const Clock::time_point start = Clock::now();
  const Grid& grid = in.grid;
  const glm::uvec3 d = grid.dims;
  const PassPlan& plan = *in.plan;
  const bool vote3 = spec.axes[0] && spec.axes[1] && spec.axes[2];
  const bool split_open = vote3 && spec.leak_aware;
  bool any_open = false;
  for (const Pass& pass : plan.passes) any_open |= pass.open;
  // Only an open pass can leak, so only then is there anything for the winding number to decide.
  const bool winding = split_open && spec.winding && any_open;
  const SlabRange range{std::min(spec.x_begin, d.x), std::min(spec.x_end, d.x)};
  if (range.x_begin >= range.x_end) return Status::Ok();
  SweepWorkspace::Buffers& buffers = *workspace->buffers;
  buffers.peak = buffers.Bytes();

  const bool plan_runs = spec.axes[1] || spec.axes[2];
  // Not with the winding vote: it narrows the runs.
  const bool may_be_together =
      spec.axes[0] && plan_runs && !winding && in.together != SweepInput::Together::kNever;
  // The crossings collected while the mesh was prepared: those of all three axes over every slab.
  const bool early = may_be_together && in.early != nullptr && in.early->usable() &&
                     spec.axes[1] && spec.axes[2] && range.x_begin == 0 && range.x_end == d.x &&
                     in.tie_sink == nullptr;
  const JobTables tables = MakeJobTables(in, /*for_collection=*/!early);
  const SampledJob sample = may_be_together && !early ? SampleJob(in.mesh->triangles, *in.positions, in.threads)
                                                      : SampledJob{{-1.0, -1.0, -1.0}, {}, {}};

  // Y and Z crossings are collected a run of slabs at a time, so that a huge grid holds only a
  // run's; the X columns run through every slab and are collected whole, first. On a job whose
  // Y and Z crossings fit one run the three axes are collected in one pass over the triangles
  // (each triangle is fetched and snapped once: most of a small job's collection); a job that
  // turns out larger drops its Y and Z parts and plans its runs. The runs are planned during
  // the X collection's pass when the axes go apart (on a small job a pass of its own was a tenth
  // of the time), or in a pass of their own.
  const std::array<double, 3>& expected = sample.crossings;
  const bool together = early || (may_be_together && (in.together == SweepInput::Together::kAlways ||
                                                     in.run_crossings == 0 ||
                                                     expected[1] + expected[2] <= kTogetherShare * double(in.run_crossings)));
  std::unique_ptr<SlabPlanner> planner;
  auto plan_on_its_own = [&] {
    planner = std::make_unique<SlabPlanner>(in);
    ParallelForChunks(in.mesh->triangles.size(), in.threads, 4096, [&](size_t chunk, size_t b, size_t e) {
      for (size_t t = b; t < e; ++t) {
        const glm::uvec3 tri = in.mesh->triangles[t];
        const glm::dvec3 p[3] = {(*in.positions)[tri[0]], (*in.positions)[tri[1]], (*in.positions)[tri[2]]};
        planner->Add(chunk, t, p);
      }
    });
  };
  std::array<AxisCrossings, 3>& axes = buffers.axes;
  std::array<KeyedParts, 3>& keyed_parts = buffers.keyed_parts;
  bool yz_collected = false;  // keyed_parts[1] and [2] hold the whole range's Y and Z crossings
  bool yz_sorted = false;     // and axes[1] and [2] those crossings sorted by column
  if (together) {
    RETURN_IF_ERROR(cancel.Check());
    std::vector<AxisCollection> collect{{0, {0, d.x}, &keyed_parts[0], expected[0]}};
    for (int axis = 1; axis < 3; ++axis)
      if (spec.axes[axis]) collect.push_back({axis, range, &keyed_parts[axis], expected[axis]});
    bool over_budget = false;
    if (early) {
      AdoptEarlyCrossings(in, tables, split_open, &keyed_parts);
    } else {
      RETURN_IF_ERROR(RasterizeCrossings(in, tables, split_open, nullptr, in.mesh->triangles.size(),
                                         collect, in.run_crossings, &over_budget, cancel, &sample));
    }
    buffers.NotePeak();
    // Kept, the Y and Z crossings are sorted on a second thread while the first sorts X: the
    // three sorts one after the other were a twentieth of a small job.
    yz_collected = !over_budget;
    yz_sorted = yz_collected && in.threads > 1;
    ParallelForChunks(yz_sorted ? 2 : 1, yz_sorted ? 2u : 1u, 1, [&](size_t task, size_t, size_t) {
      if (task == 0) {
        SortByColumn(in, collect[0], &axes[0]);
        return;
      }
      for (int axis = 1; axis < 3; ++axis)
        if (spec.axes[axis]) SortByColumn(in, {axis, range, &keyed_parts[axis]}, &axes[axis]);
    });
    buffers.NotePeak();
    times->together = true;
    times->together_dropped = over_budget;
    times->early = early;
    if (over_budget) {
      for (int axis = 1; axis < 3; ++axis)
        for (auto& part : keyed_parts[axis]) Release(&part);
      plan_on_its_own();
    }
  } else if (spec.axes[0]) {
    RETURN_IF_ERROR(cancel.Check());
    if (plan_runs) planner = std::make_unique<SlabPlanner>(in);
    auto plan_along = [&](size_t chunk, size_t t, const glm::dvec3 (&p)[3]) {
      if (planner) planner->Add(chunk, t, p);
    };
    RETURN_IF_ERROR(CollectCrossings(in, tables, 0, split_open, nullptr, in.mesh->triangles.size(),
                                     {0, d.x}, cancel, &keyed_parts[0], &axes[0], plan_along));
    buffers.NotePeak();
  } else if (plan_runs) {
    plan_on_its_own();
  }
  static const std::vector<SlabRange> kNoSpans;
  const std::vector<SlabRange>& spans = planner ? planner->spans : kNoSpans;
  std::vector<SlabRange> runs{range};
  if (planner) runs = planner->Runs(range, in.run_crossings);
  const size_t rw_words = (size_t(d.y) + 63) / 64;
  uint32_t cell = 1;
  if (winding) {
    // The refinement's two bit planes per slab (uncertain, decided) are held a run at a time.
    cell = WindingRefiner::CellFor(*in.positions, in.winding_options);
    const uint64_t slab_bytes = 2 * uint64_t(d.z) * rw_words * sizeof(uint64_t);
    const uint32_t width = uint32_t(std::max<uint64_t>(cell, kWindingRunBytes / slab_bytes / cell * cell));
    std::vector<SlabRange> narrow;
    for (const SlabRange& r : runs)
      for (uint32_t b = r.x_begin; b < r.x_end; b += width) narrow.push_back({b, std::min(r.x_end, b + width)});
    runs.swap(narrow);
  }
  const bool release = runs.size() > 1 && !winding;  // a large job: free what is done with as it goes
  const size_t rw = (size_t(d.y) + 63) / 64;
  std::vector<uint64_t>& x_leak = buffers.x_leak;
  x_leak.assign(size_t(d.z) * rw, 0);
  XToggles& x_toggles = buffers.x_toggles;
  x_toggles.offsets.assign(size_t(d.x) + 1, 0);
  x_toggles.toggles.clear();
  if (spec.axes[0]) {
    if (release)
      for (auto& part : keyed_parts[0]) Release(&part);
    RETURN_IF_ERROR(cancel.Check());
    ResolveXColumns(in, tables, split_open, release, &buffers);
    // Only the winding refinement reads the X crossings after their toggles: otherwise Y takes
    // over their pages, already faulted in, when it has fewer of its own (a cold job: none).
    if (!winding && !release && !yz_sorted && spec.axes[1] &&
        axes[1].crossings.capacity() < axes[0].crossings.capacity()) {
      axes[1].crossings.swap(axes[0].crossings);
      axes[1].offsets.swap(axes[0].offsets);
    }
  }
  RETURN_IF_ERROR(cancel.Check());
  times->crossings_ms = MsSince(start);

  const uint64_t last_mask = d.y % 64 == 0 ? ~uint64_t(0) : (uint64_t(1) << (d.y % 64)) - 1;
  std::atomic<bool> cancelled{false};
  std::vector<uint8_t> x_leak_rows(d.z, 0);
  for (uint32_t z = 0; z < d.z; ++z)
    for (size_t w = 0; w < rw; ++w) x_leak_rows[z] |= x_leak[size_t(z) * rw + w] != 0;
  const int signals = split_open ? 3 : 1;
  // Unordered: each thread sweeps a contiguous part of each run's slabs. Ordered: thread t of T
  // takes the slabs x with x % T == t and hands its slab on when the one before it has been.
  const unsigned threads = std::max(1u, in.threads);
  const unsigned workers =
      spec.ordered ? unsigned(std::max<size_t>(1, std::min<size_t>(threads, range.x_end - range.x_begin))) : 0;
  std::vector<std::unique_ptr<SweepThreadState>> states(threads);
  std::mutex turn_mutex;
  std::condition_variable turn_changed;
  uint32_t next_slab = range.x_begin;  // ordered: the slab whose rows go to the sink next
  SlabRange run;                       // the run whose Y and Z crossings are collected
  SlabRange y_slabs;                   // its Y columns (with winding, a little beyond it)
  // Winding: per run, the voxels of leaking columns and what the winding number says of them.
  std::unique_ptr<WindingRefiner> refiner;
  std::vector<uint64_t> uncertain, decided;
  bool run_uncertain = false;
  std::atomic<uint64_t> winding_voxels{0};
  double winding_ms = 0.0;
  auto sweep_slab = [&](SweepThreadState& state, uint32_t x) -> bool {
    if ((state.slabs_done++ & 7) == 0 && !cancel.Check().ok()) {
      std::lock_guard<std::mutex> lock(turn_mutex);
      cancelled = true;
      turn_changed.notify_all();
      return false;
    }
    SlabPlanes& slab = state.slab;
    auto& x_state = state.x_state;
    for (; spec.axes[0] && state.x_next <= x; ++state.x_next)
      for (uint32_t t = x_toggles.offsets[state.x_next]; t < x_toggles.offsets[state.x_next + 1]; ++t) {
        const auto [bit, mask] = x_toggles.toggles[t];
        for (uint8_t signal : {kSolid, kFull, kHalf})
          if (mask & signal) ToggleBit(x_state[SignalIndex(signal)].data(), bit);
      }
    ColumnResolver& y_resolver = *state.y_resolver;
    ColumnResolver& z_resolver = *state.z_resolver;
    if (spec.axes[1]) {
      const Crossing* c = axes[1].crossings.data();
      const BigVector<uint32_t>& offsets = axes[1].offsets;
      for (uint32_t z = 0; z < d.z; ++z) {
        const uint32_t key = z + d.z * (x - y_slabs.x_begin);
        slab.y_leak_rows[z] = y_resolver.Resolve(
            c + offsets[key], c + offsets[key + 1], [&](uint32_t k, uint8_t mask) {
              for (uint8_t bit : {kSolid, kFull, kHalf})
                if (mask & bit) {
                  ToggleBit(slab.Row(1, SignalIndex(bit), z), k);
                  slab.y_touched[SignalIndex(bit)][z] = 1;
                }
            });
      }
      for (int s = 0; s < signals; ++s)
        for (uint32_t z = 0; z < d.z; ++z)
          if (slab.y_touched[s][z]) PrefixXorRow(slab.Row(1, s, z), rw);
    }
    slab.z_first = {d.z, d.z, d.z};
    slab.z_leaks = false;
    if (spec.axes[2]) {
      const Crossing* c = axes[2].crossings.data();
      const BigVector<uint32_t>& offsets = axes[2].offsets;
      for (uint32_t y = 0; y < d.y; ++y) {
        const uint32_t key = y + d.y * (x - run.x_begin);
        const bool leaks = z_resolver.Resolve(
            c + offsets[key], c + offsets[key + 1], [&](uint32_t k, uint8_t mask) {
              for (uint8_t bit : {kSolid, kFull, kHalf})
                if (mask & bit) {
                  ToggleBit(slab.Row(2, SignalIndex(bit), k), y);
                  slab.z_first[SignalIndex(bit)] = std::min(slab.z_first[SignalIndex(bit)], k);
                }
            });
        if (leaks) {
          slab.z_leak_bits[y >> 6] |= uint64_t(1) << (y & 63);
          slab.z_leaks = true;
        }
      }
      // Toggles to parity along z: each row XORs the one before it.
      for (int s = 0; s < signals; ++s)
        for (uint32_t z = slab.z_first[s] + 1; z < d.z; ++z) {
          uint64_t* row = slab.Row(2, s, z);
          const uint64_t* prev = slab.Row(2, s, z - 1);
          for (size_t w = 0; w < rw; ++w) row[w] ^= prev[w];
        }
    }
    const int only = spec.axes[0] ? 0 : spec.axes[1] ? 1 : 2;
    uint64_t slab_winding_voxels = 0;
    for (uint32_t z = 0; z < d.z; ++z) {
      uint64_t* o = &state.out_rows[size_t(z) * rw];
      // s[0] is read only when the X axis is drawn (it is one of the three, or the only one).
      const uint64_t* s[3] = {spec.axes[0] ? &x_state[0][size_t(z) * rw] : nullptr,
                              slab.Row(1, 0, z), slab.Row(2, 0, z)};
      const bool leaks = split_open && (x_leak_rows[z] || slab.y_leak_rows[z] || slab.z_leaks);
      if (!vote3) {
        std::memcpy(o, s[only], rw * sizeof(uint64_t));
      } else if (!leaks) {
        // Without a leaking column the leak-aware vote is the plain majority.
        for (size_t w = 0; w < rw; ++w) o[w] = Majority(s[0][w], s[1][w], s[2][w]);
      } else {
        const uint64_t* full[3] = {&x_state[1][size_t(z) * rw], slab.Row(1, 1, z), slab.Row(2, 1, z)};
        const uint64_t* half[3] = {&x_state[2][size_t(z) * rw], slab.Row(1, 2, z), slab.Row(2, 2, z)};
        const uint64_t y_leak = slab.y_leak_rows[z] ? ~uint64_t(0) : 0;
        const uint64_t* decided_row =
            run_uncertain ? &decided[(size_t(x - run.x_begin) * d.z + z) * rw] : nullptr;
        for (size_t w = 0; w < rw; ++w) {
          const uint64_t sw[3] = {s[0][w], s[1][w], s[2][w]};
          const uint64_t lw[3] = {x_leak[size_t(z) * rw + w], y_leak, slab.z_leak_bits[w]};
          if ((lw[0] | lw[1] | lw[2]) == 0) {
            o[w] = Majority(sw[0], sw[1], sw[2]);
            continue;
          }
          const uint64_t fw[3] = {full[0][w], full[1][w], full[2][w]};
          const uint64_t hw[3] = {half[0][w], half[1][w], half[2][w]};
          o[w] = LeakAwareVoteWord(sw, lw, fw, hw);
          if (decided_row != nullptr) {
            const uint64_t u = lw[0] | lw[1] | lw[2];
            o[w] = WindingWord(*refiner, x, z, uint32_t(w), o[w], decided_row[w], u);
            slab_winding_voxels += std::popcount(w + 1 == rw ? u & last_mask : u);
          }
        }
      }
      o[rw - 1] &= last_mask;
    }
    if (slab_winding_voxels) winding_voxels += slab_winding_voxels;
    if (workers > 0) {
      std::unique_lock<std::mutex> lock(turn_mutex);
      turn_changed.wait(lock, [&] { return next_slab == x || cancelled; });
      if (cancelled) return false;
    }
    for (uint32_t z = 0; z < d.z; ++z) sink(x, z, &state.out_rows[size_t(z) * rw]);
    if (workers > 0) {
      std::lock_guard<std::mutex> lock(turn_mutex);
      next_slab = x + 1;
      turn_changed.notify_all();
    }
    // Back to all zero for the next slab.
    for (int s = 0; s < signals; ++s) {
      for (uint32_t z = 0; z < d.z; ++z)
        if (slab.y_touched[s][z]) {
          std::fill_n(slab.Row(1, s, z), rw, 0);
          slab.y_touched[s][z] = 0;
        }
      if (slab.z_first[s] < d.z)
        std::fill(slab.planes[2][s].begin() + size_t(slab.z_first[s]) * rw, slab.planes[2][s].end(), 0);
    }
    if (slab.z_leaks) std::fill(slab.z_leak_bits.begin(), slab.z_leak_bits.end(), 0);
    return true;
  };
  auto state_of = [&](size_t thread) -> SweepThreadState& {
    if (!states[thread]) {
      states[thread] = std::make_unique<SweepThreadState>(d, rw, signals);
      states[thread]->y_resolver =
          std::make_unique<ColumnResolver>(plan, tables, 1, d.y, split_open, in.column_rows);
      states[thread]->z_resolver =
          std::make_unique<ColumnResolver>(plan, tables, 2, d.z, split_open, in.column_rows);
    }
    return *states[thread];
  };

  double collect_ms = 0.0;
  const Clock::time_point sweep_start = Clock::now();
  std::vector<uint32_t> run_triangles;
  for (const SlabRange& next : runs) {
    run = next;
    y_slabs = run;
    if (winding) {
      // The refinement's cells are aligned to the grid: their corners reach a little beyond.
      const auto [first, end] = WindingColumnSlabs(cell, in.grid.offset.x, d.x, run.x_begin, run.x_end);
      y_slabs = {first, end};
    }
    const Clock::time_point collect_start = Clock::now();
    const uint32_t* triangles = nullptr;
    size_t count = in.mesh->triangles.size();
    if (runs.size() > 1) {
      run_triangles.clear();
      for (uint32_t t = 0; t < spans.size(); ++t)
        if (spans[t].x_begin < y_slabs.x_end && y_slabs.x_begin < spans[t].x_end) run_triangles.push_back(t);
      triangles = run_triangles.data();
      count = run_triangles.size();
    }
    for (int axis = 1; axis < 3; ++axis) {
      if (!spec.axes[axis]) continue;
      RETURN_IF_ERROR(cancel.Check());
      if (yz_collected) {
        if (!yz_sorted) SortByColumn(in, {axis, run, &keyed_parts[axis]}, &axes[axis]);
      } else {
        RETURN_IF_ERROR(CollectCrossings(in, tables, axis, split_open, triangles, count,
                                         axis == 1 ? y_slabs : run, cancel, &keyed_parts[0],
                                         &axes[axis]));
      }
      buffers.NotePeak();
    }
    collect_ms += MsSince(collect_start);
    run_uncertain = false;
    if (winding) {
      const Clock::time_point winding_start = Clock::now();
      RETURN_IF_ERROR(DecideLeakingVoxels(in, tables, run, y_slabs, buffers, cancel, &refiner,
                                          &uncertain, &decided, &run_uncertain));
      winding_ms += MsSince(winding_start);
    }
    const uint32_t width = run.x_end - run.x_begin;
    if (workers > 0) {
      // Every thread runs, even one without a slab in this run: the turns need them all.
      ParallelForChunks(workers, workers, 1, [&](size_t t, size_t, size_t) {
        SweepThreadState& state = state_of(t);
        // Slab x is thread (x % workers)'s; this run's first one of thread t:
        uint32_t x = run.x_begin + uint32_t((t + workers - run.x_begin % workers) % workers);
        for (; x < run.x_end; x += workers)
          if (!sweep_slab(state, x)) return;
      });
    } else {
      ParallelForChunks(width, threads, 4, [&](size_t t, size_t xb, size_t xe) {
        SweepThreadState& state = state_of(t);
        for (uint32_t x = run.x_begin + uint32_t(xb); x < run.x_begin + xe; ++x)
          if (!sweep_slab(state, x)) return;
      });
    }
    if (cancelled) return cancel.Check();
  }
  times->crossings_ms += collect_ms;
  times->sweep_ms = MsSince(sweep_start) - collect_ms;
  times->winding_ms = winding_ms;
  times->winding_voxels = winding_voxels;
  if (refiner) times->winding_evaluations = refiner->evaluations();
  return Status::Ok();
}

Status RefineSolidByWinding(const SweepInput& in, const std::array<const BitVolume*, 3>& leaks,
                            const CancelToken& cancel, BitVolume* solid, WindingCounts* counts) {
  const glm::uvec3 d = in.grid.dims;
  const size_t rw = (size_t(d.y) + 63) / 64;
  const uint64_t last_mask = d.y % 64 == 0 ? ~uint64_t(0) : (uint64_t(1) << (d.y % 64)) - 1;
  std::vector<uint64_t> uncertain(size_t(d.x) * d.z * rw, 0);
  bool any = false;
  std::vector<uint64_t> row(rw);
  for (uint32_t x = 0; x < d.x; ++x)
    for (uint32_t z = 0; z < d.z; ++z) {
      uint64_t* u = &uncertain[(size_t(x) * d.z + z) * rw];
      for (int axis = 0; axis < 3; ++axis) {
        if (leaks[axis] == nullptr || leaks[axis]->word_count() == 0) continue;
        ExpandColumnRow(*leaks[axis], axis, x, z, rw, last_mask, row.data());
        for (size_t w = 0; w < rw; ++w) u[w] |= row[w];
      }
      for (size_t w = 0; w < rw; ++w) any |= u[w] != 0;
    }
  if (!any) return Status::Ok();
  JobTables tables = MakeJobTables(in);
  AxisCrossings y_axis;
  KeyedParts parts;
  RETURN_IF_ERROR(CollectCrossings(in, tables, 1, /*split_open=*/true, nullptr,
                                   in.mesh->triangles.size(), {0, d.x}, cancel, &parts, &y_axis));
  ASSIGN_OR_RETURN(std::unique_ptr<WindingRefiner> refiner,
                   WindingRefiner::Create(*in.mesh, *in.positions, d, in.grid.offset,
                                          in.winding_options));
  std::vector<uint64_t> decided(uncertain.size(), 0);
  DecideSlabs(in, *refiner, y_axis, 0, {0, d.x}, uncertain.data(), decided.data());
  RETURN_IF_ERROR(cancel.Check());
  for (uint32_t x = 0; x < d.x; ++x)
    for (uint32_t z = 0; z < d.z; ++z) {
      const uint64_t* u = &uncertain[(size_t(x) * d.z + z) * rw];
      const uint64_t* v = &decided[(size_t(x) * d.z + z) * rw];
      uint64_t* o = solid->Row(x, z);
      for (size_t w = 0; w < rw; ++w) {
        o[w] = WindingWord(*refiner, x, z, uint32_t(w), o[w], v[w], u[w]);
        counts->voxels += std::popcount(u[w]);
      }
    }
  counts->evaluations += refiner->evaluations();
  return Status::Ok();
}

}  // namespace voxel::gpu
