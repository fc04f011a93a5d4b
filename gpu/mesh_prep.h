// Mesh preparation on the CPU: weld, drop degenerate triangles, split into groups.
//
// Groups are the paper's "vertex grouping" (connected components through shared welded
// vertices), made adaptive: open components whose boundary edges nearly coincide with the
// boundary of another open component (seams of one surface exported as separate pieces) are
// joined, because per-piece parity of such pieces is garbage while their joint parity is right.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "common/mesh.h"
#include "common/status.h"

namespace voxel::gpu {

enum class Grouping {
  kAdaptive,    // components, then open pieces with coinciding seams joined (default)
  kComponents,  // the paper: connected components of the welded mesh only
  kSingle,      // the whole mesh is one group (the paper's "traditional" method)
};

struct PrepOptions {
  Grouping grouping = Grouping::kAdaptive;
  // Open pieces are joined when their boundaries come within this distance (world units).
  // The engine sets it to a fraction of a voxel.
  double join_tolerance = 0.0;
  // Threads the preparation may use (the calling thread and gpu/parallel_for.h's helpers).
  unsigned threads = 1;
  // Asked between stages and every few thousand boundary vertices of the join of open pieces
  // (whose queries grow with how crowded the pieces are): true ends the preparation early,
  // with PreparedMesh::stopped set. Null: never. With threads > 1 it may be asked from two
  // threads at once (the join's shares).
  std::function<bool()> stop;
  // Fill PreparedMesh::source_group.
  bool source_groups = false;
};

struct Group {
  uint32_t first_triangle = 0;  // range in PreparedMesh::triangles
  uint32_t triangle_count = 0;
  Box3 bounds;                  // of the group's vertices
  // Closed = every welded edge is used by an even number of the group's triangles. Parity
  // along any ray is then even, so the group can never leak and may be clipped to its box.
  bool closed = false;
};

struct PreparedMesh {
  std::vector<glm::vec3> positions;   // welded: each distinct position once
  std::vector<glm::uvec3> triangles;  // non-degenerate, sorted by group
  std::vector<Group> groups;
  uint32_t triangles_in = 0;
  uint32_t dropped_degenerate = 0;     // repeated welded index or zero area
  uint32_t dropped_invalid = 0;        // index out of range or non-finite position
  uint32_t components = 0;             // before adaptive joining
  // The most bytes the adaptive join of open pieces held at once (its boundary segments, their
  // grid, the pairs found), about: EstimateSeamBytes (gpu/job_memory.h) bounds it.
  uint64_t seam_bytes = 0;
  // PrepOptions::stop said so: the rest of the mesh is not to be used.
  bool stopped = false;
  // With PrepOptions::source_groups: per input triangle, the group it went to, or kDropped.
  static constexpr uint32_t kDropped = ~uint32_t(0);
  std::vector<uint32_t> source_group;
};

// Edges used an odd number of times by `triangles` (three distinct corners each, below
// vertex_count), as sorted unique keys (smaller index in the high half).
std::vector<uint64_t> OddEdges(const std::vector<glm::uvec3>& triangles, size_t vertex_count);

// The boundary edges PrepareMesh finds in `mesh` (welded, degenerate and invalid triangles
// dropped): what its join of open pieces works on. About half of PrepareMesh's work
// (docs/engine.md).
uint64_t CountBoundaryEdges(const Mesh& mesh);

// Never fails on odd geometry (degenerate, non-manifold, inconsistent orientation are all
// fine); out-of-range indices and non-finite positions drop their triangles and are counted.
PreparedMesh PrepareMesh(const Mesh& mesh, const PrepOptions& options);

}  // namespace voxel::gpu
