// The winding vote's refinement: the voxels of leaking columns decided by the mesh's generalized
// winding number w (inside when w >= 1/2), with few evaluations of it.
//
// Why few suffice: along a Y column, w jumps by the crossing's sign (+1 entering through a back
// face, -1 leaving through a front face) where the column crosses the surface, and is smooth
// in between. So within a cell whose Y columns start at y0, D(p) = w(p) - J(p), J(p) = the signed
// crossings of p's column in (y0, y], does not jump where p's own column crosses the surface.
// It still jumps where the surface cuts the cell's y0 face (columns on either side start on
// different sides of it) and where the surface ends inside the cell (a boundary edge). A cell is
// therefore decided from w at its 8 corners: D interpolated trilinearly, w = J + D per voxel,
// unless
//  - the corners' D spread more than `smooth_spread` (a jump between them), or a boundary edge
//    of the mesh comes within a voxel of the cell: the cell is split in 8 (down to single
//    voxels, evaluated);
//  - a voxel's interpolated w lies within `margin` of 1/2: the cell is split, and in a cell
//    too small to split such voxels are evaluated.
// Near the surface and near holes cells are split down to voxels, so the cost follows the
// leaking region's surface and hole area, not its volume (docs/benchmarks.md has the counts).
// This is a heuristic, not a bound: a jump of D whose corners happen to agree, or a level set of
// w that bends between corners, can be missed; docs/accuracy.md measures what it gets against
// the exact truth.
//
// Deterministic: the voxels decided do not depend on threads or on how callers split the slabs
// into calls (a split job's ranges get the whole job's voxels).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

#include "common/status.h"
#include "gpu/mesh_prep.h"
#include "gpu/winding/fast_winding_number.h"

namespace voxel::gpu {

// One crossing of a Y column: voxels y >= k lie past it; sign +1 entering (back-facing),
// -1 leaving (front-facing).
struct ColumnCrossing {
  uint32_t k;
  int32_t sign;
};

// Appends the crossings of Y column (x, z) to *out, in any order (the caller clears it).
using YColumnCrossings = std::function<void(uint32_t x, uint32_t z, std::vector<ColumnCrossing>* out)>;

struct WindingRefineOptions {
  WindingOptions field;         // the fast evaluator's accuracy
  double smooth_spread = 0.25;  // corner D range above which a cell is split
  double margin = 0.05;           // interpolated w this close to 1/2 is refined
  uint32_t cell = 0;            // top cell edge in voxels (a power of two); 0: from the grid
};

// The slabs [first, second) whose Y columns Decide(x_begin, x_end, ...) reads, for a refiner
// with this cell edge, grid offset along x and nx (callers collect them before it exists).
std::pair<uint32_t, uint32_t> WindingColumnSlabs(uint32_t cell, uint32_t offset, uint32_t nx,
                                                 uint32_t x_begin, uint32_t x_end);

class WindingRefiner {
 public:
  // `positions` in the job's grid units (voxel (x, y, z) spans [x, x + 1] x ...), indexed by
  // mesh.triangles, with the orientation the crossings' signs use; `dims` the job's grid and
  // `offset` where it lies in the whole grid (Grid::offset: a job cropped to the mesh's window).
  // Cells are aligned to the whole grid and sized by the mesh, so that a cropped job decides
  // the voxels the whole grid's job does. INVALID_ARGUMENT from the evaluator (bad options,
  // non-finite positions).
  static StatusOr<std::unique_ptr<WindingRefiner>> Create(const PreparedMesh& mesh,
                                                          const std::vector<glm::dvec3>& positions,
                                                          glm::uvec3 dims, glm::uvec3 offset,
                                                          const WindingRefineOptions& options = {});
  ~WindingRefiner();
  WindingRefiner(const WindingRefiner&) = delete;
  WindingRefiner& operator=(const WindingRefiner&) = delete;

  uint32_t cell() const { return cell_; }
  // The top cell edge Create picks: the mesh's longest side (grid units) / 32, a power of two
  // in [2, 64].
  static uint32_t CellFor(const std::vector<glm::dvec3>& positions, const WindingRefineOptions& options);

  // Decides the voxels of slabs [x_begin, x_end) whose bit is set in `uncertain`: the same bit
  // of `decided` becomes w >= 1/2 (bits not uncertain are left as they are). Both hold rows
  // (x - x_begin) * nz + z of ceil(ny / 64) words, bits y. `columns` must give the Y columns of
  // slabs WindingColumnSlabs(cell(), offset.x, nx, x_begin, x_end) (the range's cells reach a
  // little beyond it). Const and thread-safe: callers may run disjoint ranges on several
  // threads, and the voxels decided do not depend on how the grid's slabs are split into calls
  // (cells are aligned to the grid).
  void Decide(uint32_t x_begin, uint32_t x_end, const uint64_t* uncertain,
              const YColumnCrossings& columns, uint64_t* decided) const;
  // Splits the job's slabs [x_begin, x_end) into `parts` ranges of whole cells (as even as
  // cells allow; some may be empty), for Decide calls on several threads.
  std::pair<uint32_t, uint32_t> CellRange(uint32_t x_begin, uint32_t x_end, size_t part,
                                          size_t parts) const;

  // Voxel (x, y, z) by one evaluation: w >= 1/2 at its center. Callers check with it the
  // decided voxels where another vote disagrees, so that no voxel is decided by
  // interpolation against that vote's answer (the leak-aware vote is exact where it is sure).
  bool Inside(uint32_t x, uint32_t y, uint32_t z) const {
    return field_->Evaluate(glm::dvec3(x, y, z) + 0.5) >= 0.5;
  }

  uint64_t evaluations() const { return field_->evaluations(); }
  uint64_t memory_bytes() const;

 private:
  class Block;
  WindingRefiner() = default;

  // Boundary edges (oriented edge uses that do not cancel), bucketed by cell, for the test
  // "a boundary edge passes through the box of these corners' centers (a quarter voxel more)".
  bool NearBoundary(const glm::uvec3& lo, const glm::uvec3& hi) const;

  std::unique_ptr<FastWindingNumber> field_;
  glm::uvec3 dims_{0};
  glm::uvec3 offset_{0};
  uint32_t cell_ = 8;
  WindingRefineOptions options_;
  struct Segment {
    glm::dvec3 a, b;    // the edge's ends, grid units
    glm::dvec3 lo, hi;  // and its box
  };
  std::vector<Segment> segments_;
  glm::uvec3 buckets_{0};               // per axis: ceil(dims / cell)
  std::vector<uint32_t> bucket_offsets_;  // per bucket: its segments are [offsets[b], offsets[b + 1])
  std::vector<uint32_t> bucket_segments_;
};

}  // namespace voxel::gpu
