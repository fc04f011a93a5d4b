// What one job is expected to hold at its peak, estimated from the mesh and grid before it
// runs: the number admission (server/job_queue.h) reserves against the memory budget.
//
// Two engines, two models:
// - The CPU backend's crossing sweep (gpu/cpu/crossing_sweep.h) on a solid job holds no volume
//   of the grid: per axis the column offsets of the job's window and its crossings (each
//   triangle covers its projected area in columns on average, never more than its projected
//   bounding box holds), the X toggles, and each thread's slab planes. O(surface), not O(volume);
//   on large grids the Y and Z crossings are held a run of slabs at a time (kSweepRunCrossings),
//   so that only the X axis's are O(surface).
// - Every other job (the GL backend, surface modes, the pass-by-pass CPU path) holds up to
//   kMaxVolumesPerJob bit volumes of the grid (JobVolumeBytes).
// Before either, the preparation (gpu/mesh_prep.h) holds its own temporaries, the join of open
// pieces along their seams above all (a triangle soup makes every edge a boundary edge); the
// job's peak is the larger of the two stages, or their sum where the sweep collects its
// crossings while the mesh is prepared (kEarlyCrossingsMinTriangles).
// Neither counts the caller's own output (a returned volume, a reply buffer): callers add it.
// tests/gpu/job_memory_test.cc holds the sweep's estimate against the bytes it allocates.
#pragma once

#include <array>
#include <cstdint>

#include <glm/vec3.hpp>

#include "common/grid.h"
#include "common/mesh.h"
#include "gpu/voxelizer.h"

namespace voxel::gpu {

// The Y and Z crossings the sweep holds at once by default (SweepInput::run_crossings).
inline constexpr uint64_t kSweepRunCrossings = uint64_t(4) << 20;
// The winding vote's two bit planes per slab (voxels to decide, and decided) held for a run of
// slabs at most: runs are narrowed to fit.
inline constexpr uint64_t kWindingRunBytes = uint64_t(32) << 20;
// The winding vote's memory per triangle: the evaluator (bun_zipper's 69k triangles: 8.6 MiB,
// 130 bytes each) and the boundary-edge sort (3 x 16 bytes), rounded up.
inline constexpr double kWindingBytesPerTriangle = 200.0;

// Meshes of at least this many triangles have a sweep job's crossings collected while the mesh
// is prepared (gpu/cpu/crossing_sweep.h EarlyCrossings), on a sweep of two threads or more.
inline constexpr size_t kEarlyCrossingsMinTriangles = 32768;

struct EngineMemory {
  bool sweep = false;  // the worker's backend renders the whole solid (RendersWholeSolid)
  unsigned threads = 1;  // the sweep's threads
  // The sweep's Y and Z crossings held at once (gpu/cpu/crossing_sweep.h SweepInput); 0: all.
  uint64_t run_crossings = kSweepRunCrossings;
};

// Columns (centers at half-integers) a triangle, in grid units, covers along `axis`: its
// projected area, the mean over its position, and never more than its projected bounding box
// holds.
double ExpectedColumns(const glm::dvec3 (&p)[3], int axis);

// Columns each axis's crossings would number for `mesh` on `grid`'s window, summed over the
// triangles, with a 10% margin.
std::array<uint64_t, 3> EstimateCrossings(const Mesh& mesh, const Grid& grid);

// The job's peak: the larger of its preparation's (EstimatePrepBytes) and its passes'
// (EstimateJobBytes).
uint64_t EstimateEngineBytes(const Mesh& mesh, const Grid& grid, const VoxelizeOptions& options,
                             const EngineMemory& engine);

// The passes: the prepared mesh, the backend's positions and the sweep's buffers or volumes.
uint64_t EstimateJobBytes(const Mesh& mesh, const Grid& grid, const VoxelizeOptions& options,
                          const EngineMemory& engine);

// PrepareMesh (gpu/mesh_prep.h) at its peak, at most: the welded copy, the boundary edges, the
// components and, under adaptive grouping, the join of open pieces along their seams, for the
// boundary edges it will find (CountBoundaryEdges: a weld and an edge count, about half of the
// preparation's work). A triangle soup has three a triangle.
uint64_t EstimatePrepBytes(const Mesh& mesh, const VoxelizeOptions& options);
// The same for a known count of boundary edges.
uint64_t EstimatePrepBytes(const Mesh& mesh, const VoxelizeOptions& options,
                           uint64_t boundary_edges);

// The join of open pieces along their seams (PreparedMesh::seam_bytes), at most, for that many
// boundary edges.
uint64_t EstimateSeamBytes(uint64_t boundary_edges, size_t vertices, size_t triangles);

}  // namespace voxel::gpu
