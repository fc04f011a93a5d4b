#include "gpu/job_memory.h"

#include <algorithm>
#include <cmath>

#include <glm/common.hpp>
#include <glm/ext/vector_int3_sized.hpp>

#include "gpu/grid_space.h"
#include "gpu/mesh_prep.h"


namespace voxel::gpu {
namespace {

// The sweep's bytes per element (crossing_sweep.cc): a crossing is 8 bytes once sorted and 12
// in its thread's unsorted part, which push_back grows by doubling (up to 2x its size); the
// unsorted parts are shared by the axes, one axis at a time. An X crossing makes at most two
// toggles, 8 bytes each, through parts of 12 reserved at two a crossing.
constexpr double kBytesPerSortedCrossing = 8.0;
constexpr double kBytesPerUnsortedCrossing = 12.0 * 2.0;
constexpr double kBytesPerXToggles = 8.0 * 2.0;
constexpr double kBytesPerXToggleParts = 12.0 * 2.0;
constexpr double kBytesPerColumn = 4.0;  // offsets

// The job's window in voxels: the mesh's voxel box and one voxel more (as Voxelizer crops).
glm::dvec3 WindowDims(const Mesh& mesh, const Grid& grid) {
  glm::dvec3 lo(1e300), hi(-1e300);
  for (const glm::vec3& p : mesh.positions) {
    const glm::dvec3 g = (glm::dvec3(p) - grid.origin) / grid.voxel_size;
    lo = glm::min(lo, g);
    hi = glm::max(hi, g);
  }
  const glm::dvec3 dims(grid.dims);
  lo = glm::clamp(glm::floor(lo) - 1.0, glm::dvec3(0), dims);
  hi = glm::clamp(glm::ceil(hi) + 1.0, glm::dvec3(0), dims);
  return glm::max(hi - lo, glm::dvec3(0));
}

// std::floor and std::ceil, exactly (signs of zero aside), without the library call: integers
// where the value is far inside int64's range, the library for the rest (huge, not finite).
double Floor(double x) { return std::abs(x) < 0x1p52 ? double(FloorToInt(x)) : std::floor(x); }
double Ceil(double x) { return std::abs(x) < 0x1p52 ? double(CeilToInt(x)) : std::ceil(x); }

// ExpectedColumns with the axis known at compile time: a glm vector's [] with an index known
// only at run time is a switch, and this runs three times per triangle for the estimate.
template <int kAxis>
double ExpectedColumnsAlong(const glm::dvec3 (&p)[3]) {
  constexpr int u = (kAxis + 1) % 3, v = (kAxis + 2) % 3;
  const double u0 = p[0][u], u1 = p[1][u], u2 = p[2][u];
  const double v0 = p[0][v], v1 = p[1][v], v2 = p[2][v];
  const double area = std::abs((u1 - u0) * (v2 - v0) - (v1 - v0) * (u2 - u0)) / 2.0;
  const double lo_u = std::min(std::min(u0, u1), u2), hi_u = std::max(std::max(u0, u1), u2);
  const double lo_v = std::min(std::min(v0, v1), v2), hi_v = std::max(std::max(v0, v1), v2);
  const double box = std::max(0.0, Floor(hi_u - 0.5) - Ceil(lo_u - 0.5) + 1) *
                     std::max(0.0, Floor(hi_v - 0.5) - Ceil(lo_v - 0.5) + 1);
  return std::min(box, area);
}

}  // namespace

uint64_t EstimateSeamBytes(uint64_t boundary_edges, size_t vertices, size_t triangles) {
  if (boundary_edges == 0) return 0;
  // Per boundary edge (JoinSeams, gpu/mesh_prep.cc): the segment and its component (12), two
  // boundary vertices (8), the grid at its build's peak (132: at most 8 listings a segment, each
  // a cell, a segment and its component, and at most 8 cells a segment; where each segment's
  // listings end) and the pairs found (64: the list compacts when it has doubled what it kept,
  // and every mesh measured kept under one unmatched pair a boundary vertex; the first 64k pairs
  // before any compaction, in each of the two threads' shares). Per vertex a flag and its
  // component; per triangle (a component at most) the join's own union-find and numbering, and
  // for each of two shares its union-find and the vertex each component was last paired with.
  const double per_edge = 12.0 + 8.0 + 132.0 + 64.0;
  return uint64_t(per_edge * double(boundary_edges) + 5.0 * double(vertices) +
                  28.0 * double(triangles) + (4 << 20));
}

uint64_t EstimatePrepBytes(const Mesh& mesh, const VoxelizeOptions& options) {
  return EstimatePrepBytes(mesh, options, CountBoundaryEdges(mesh));
}

uint64_t EstimatePrepBytes(const Mesh& mesh, const VoxelizeOptions& options,
                           uint64_t boundary_edges) {
  const double v = double(mesh.positions.size()), t = double(mesh.triangles.size());
  // Welding (the copy, a table at most 4 slots a vertex, the map), the boundary edges (their
  // buckets, 12 bytes a triangle, and the edges), the components (a union-find, each vertex's
  // and each triangle's component), the sort by group and the renumbering.
  const double weld = 12.0 * v + 16.0 * v + 4.0 * v + 12.0 * t;
  const double odd = 4.0 * v + 1.0 * v + 12.0 * t + 24.0 * t;
  const double components = 8.0 * v + 4.0 * t;
  const double sorted = 12.0 * t + 16.0 * v;
  const bool joins = options.method == Method::kGrouped && options.grouping == Grouping::kAdaptive &&
                     options.join_tolerance_voxels > 0.0;
  const double seams =
      joins ? double(EstimateSeamBytes(boundary_edges, mesh.positions.size(), mesh.triangles.size()))
            : 0.0;
  return uint64_t(std::ceil(weld + odd + components + sorted + seams));
}

double ExpectedColumns(const glm::dvec3 (&p)[3], int axis) {
  switch (axis) {
    case 0: return ExpectedColumnsAlong<0>(p);
    case 1: return ExpectedColumnsAlong<1>(p);
    default: return ExpectedColumnsAlong<2>(p);
  }
}

std::array<uint64_t, 3> EstimateCrossings(const Mesh& mesh, const Grid& grid) {
  std::array<double, 3> columns{0, 0, 0};
  const double scale = 1.0 / grid.voxel_size;
  for (const glm::uvec3& t : mesh.triangles) {
    glm::dvec3 p[3];
    for (int k = 0; k < 3; ++k) {
      if (t[k] >= mesh.positions.size()) return {0, 0, 0};  // not a mesh the engine takes
      p[k] = (glm::dvec3(mesh.positions[t[k]]) - grid.origin) * scale;
    }
    columns[0] += ExpectedColumnsAlong<0>(p);
    columns[1] += ExpectedColumnsAlong<1>(p);
    columns[2] += ExpectedColumnsAlong<2>(p);
  }
  // The sum of many such counts strays little from its mean; the margin covers the rest.
  constexpr double kMargin = 1.1;
  return {uint64_t(std::ceil(columns[0] * kMargin)), uint64_t(std::ceil(columns[1] * kMargin)),
          uint64_t(std::ceil(columns[2] * kMargin))};
}

uint64_t EstimateEngineBytes(const Mesh& mesh, const Grid& grid, const VoxelizeOptions& options,
                             const EngineMemory& engine) {
  // The preparation's temporaries are gone before the passes start, unless the crossings are
  // collected meanwhile. Its boundary edges are counted (a weld) only where, were every edge
  // one, the preparation could matter.
  const uint64_t job = EstimateJobBytes(mesh, grid, options, engine);
  const uint64_t prep_bound = EstimatePrepBytes(mesh, options, 3 * uint64_t(mesh.triangles.size()));
  const bool three_axes = options.method == Method::kGrouped || options.method == Method::kTraditional;
  const bool early = engine.sweep && engine.threads >= 2 && options.mode == Mode::kSolid &&
                     three_axes && options.vote != Vote::kWinding &&
                     mesh.triangles.size() >= kEarlyCrossingsMinTriangles;
  if (early) {
    // The collection's tables of the input positions (in grid units, snapped, finite or not)
    // and each input triangle's group (and, in the preparation, its input index).
    const double tables = double(mesh.positions.size()) * (sizeof(glm::dvec3) + sizeof(glm::i64vec3) + 1) +
                          double(mesh.triangles.size()) * 2 * sizeof(uint32_t);
    const uint64_t prep = prep_bound <= job ? prep_bound : EstimatePrepBytes(mesh, options);
    return job + prep + uint64_t(tables);
  }
  if (prep_bound <= job) return job;
  return std::max(job, EstimatePrepBytes(mesh, options));
}

uint64_t EstimateJobBytes(const Mesh& mesh, const Grid& grid, const VoxelizeOptions& options,
                          const EngineMemory& engine) {
  // The prepared mesh (welded copy, groups) and the backend's positions in grid units.
  const double prep = double(mesh.positions.size()) * (sizeof(glm::vec3) + sizeof(glm::dvec3)) +
                      double(mesh.triangles.size()) * (sizeof(glm::uvec3) + 2 * sizeof(uint32_t));
  const bool three_axes = options.method == Method::kGrouped || options.method == Method::kTraditional;
  const bool winding = options.vote == Vote::kWinding && three_axes && options.mode != Mode::kSurface;
  // The winding vote (when a column leaks): the evaluator's tree and triangle corners, the
  // boundary-edge sort, the refiner's cache.
  const double winding_mesh = winding ? kWindingBytesPerTriangle * double(mesh.triangles.size()) : 0.0;
  if (!engine.sweep || options.mode != Mode::kSolid) {
    // The pass-by-pass path refines the voted volume: two more volumes' worth of rows and
    // its own Y crossings.
    const double refine = winding ? winding_mesh + 2.0 * double((grid.VoxelCount() + 7) / 8) +
                                        kBytesPerSortedCrossing * double(EstimateCrossings(mesh, grid)[1])
                                  : 0.0;
    return JobVolumeBytes(grid) + uint64_t(prep + refine);
  }

  const glm::dvec3 w = WindowDims(mesh, grid);
  const std::array<uint64_t, 3> c = EstimateCrossings(mesh, grid);
  const double x_columns = kBytesPerColumn * (w.y * w.z + 1);
  const double yz = double(c[1] + c[2]);
  // The three axes are rasterized in one pass (their unsorted parts alive together) unless the
  // winding vote narrows the runs.
  const bool together = three_axes && !winding;
  const double yz_columns = kBytesPerColumn * (w.z * w.x + w.x * w.y + 2);
  // The sweep's snapped corners, one per position.
  double bytes = prep + double(mesh.positions.size()) * sizeof(glm::i64vec3);
  if (engine.run_crossings == 0 || yz <= double(engine.run_crossings)) {
    // One run: every axis's crossings at once.
    const double unsorted = together ? double(c[0] + c[1] + c[2]) : double(std::max({c[0], c[1], c[2]}));
    bytes += x_columns + yz_columns + kBytesPerSortedCrossing * double(c[0] + c[1] + c[2]) +
             kBytesPerUnsortedCrossing * unsorted +
             (kBytesPerXToggles + kBytesPerXToggleParts) * double(c[0]);
  } else {
    // Runs of slabs: first the X crossings and their toggles, then the toggles and one run's
    // Y and Z crossings at a time (a run is cut before it passes the budget; its column
    // offsets follow its width, taken at twice the mean for uneven meshes).
    const double run = double(engine.run_crossings);
    // Together, the X pass also holds Y and Z crossings up to the budget before it gives them up
    // (or, when they fit after all, the one run's of them).
    const double x_phase = x_columns + (kBytesPerSortedCrossing + kBytesPerUnsortedCrossing +
                                        kBytesPerXToggles) * double(c[0]) +
                           (together ? yz_columns + (kBytesPerSortedCrossing + kBytesPerUnsortedCrossing) * run
                                     : 0.0);
    const double run_width = std::min(w.x, 2.0 * w.x * run / yz + 1.0);
    const double run_phase = kBytesPerXToggles * double(c[0]) +
                             kBytesPerColumn * (w.z + w.y) * run_width +
                             (kBytesPerSortedCrossing + kBytesPerUnsortedCrossing) * run;
    // The winding vote keeps the X crossings for the whole sweep (its runs need no more).
    const double kept_x = winding ? x_columns + kBytesPerSortedCrossing * double(c[0]) : 0.0;
    bytes += std::max(x_phase, run_phase + kept_x);
  }
  if (winding) {
    // A run's two bit planes per slab, at most kWindingRunBytes.
    const double planes = 2.0 * w.x * w.z * std::ceil(w.y / 64.0) * 8.0;
    bytes += winding_mesh + std::min(planes, double(kWindingRunBytes));
  }
  // Per thread: 3 axes x 3 signals of slab planes, the X state, the output rows; and one
  // slab of the full grid for the caller's sink.
  const double plane = w.z * std::ceil(w.y / 64.0) * 8.0;
  bytes += double(std::max(1u, engine.threads)) * plane * (9 + 3 + 1);
  bytes += double(grid.dims.z) * std::ceil(double(grid.dims.y) / 64.0) * 8.0 * 2;
  return uint64_t(std::ceil(bytes));
}

}  // namespace voxel::gpu
