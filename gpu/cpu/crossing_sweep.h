// The CPU backend's whole-job solid in one pass over memory: every pass's column crossings of
// each axis are collected once, each column's crossings are resolved into that axis's vote
// inputs (solid, leak, winding estimate) as toggle positions, and the vote is written once,
// x slab by x slab. No per-axis volume exists: memory is the crossings, one column plane per
// X signal and a few slab planes per thread.
//
// Same voxels as driving CpuSliceBackend::RenderPass pass by pass and voting with gpu/vote.h
// (tests/gpu/crossing_sweep_test.cc holds the two equal on every method, vote and mesh).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include <glm/vec3.hpp>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/status.h"
#include "gpu/job_memory.h"
#include "gpu/mesh_prep.h"
#include "gpu/pass_plan.h"
#include "gpu/slice_backend.h"
#include "gpu/winding/winding_refiner.h"

namespace voxel::gpu {

class CancelToken;
class EarlyCrossings;

struct SweepSpec {
  std::array<bool, 3> axes{true, true, true};  // axes drawn; one alone is taken as the result
  bool leak_aware = true;                      // with all three axes: gpu/vote.h's leak-aware vote
  // With leak_aware: voxels in a leaking column of any axis are decided by the mesh's winding
  // number instead (gpu/winding/winding_refiner.h); the others keep the leak-aware vote.
  bool winding = false;
  // Rows reach the sink in order (x ascending, then z) and one at a time, for streaming;
  // otherwise in any order from several threads.
  bool ordered = false;
  // Only slabs [x_begin, x_end) of the grid are made (clamped to the grid); the X parity of
  // their columns still counts every crossing before them.
  uint32_t x_begin = 0;
  uint32_t x_end = UINT32_MAX;
};

struct SweepInput {
  const PreparedMesh* mesh = nullptr;
  const PassPlan* plan = nullptr;
  const std::vector<glm::dvec3>* positions = nullptr;  // grid units, as the backend snaps them
  int subpixel_bits = 16;
  Grid grid;
  unsigned threads = 1;
  // When set, voxels whose value hinges on a near-tie are ORed in (as RenderPass does).
  BitVolume* tie_sink = nullptr;
  // The Y and Z crossings held at once, about: slabs are swept in runs whose crossings fit, so
  // that memory stays bounded on huge grids (the X crossings are held whole). 0: one run.
  uint64_t run_crossings = kSweepRunCrossings;
  // Whether the three axes are rasterized in one pass over the triangles: kAuto when a sample of
  // the triangles says their Y and Z crossings fit one run. A job that turns out not to fit
  // drops its Y and Z crossings and goes on in runs; tests force both ways.
  enum class Together { kAuto, kAlways, kNever };
  Together together = Together::kAuto;
  // How a column meeting several passes is resolved: kAuto picks, per column, sorting its
  // crossings or bit rows of its passes' parities, by which costs less; tests force each.
  enum class ColumnRows { kAuto, kAlways, kNever };
  ColumnRows column_rows = ColumnRows::kAuto;
  WindingRefineOptions winding_options;  // SweepSpec::winding
  // Crossings of the three axes collected while the mesh was prepared (usable()): the sweep
  // takes them instead of collecting its own, when it collects the axes together over the
  // whole range.
  EarlyCrossings* early = nullptr;
};

struct SweepTimes {
  double crossings_ms = 0.0;  // rasterization and sorting by column
  double sweep_ms = 0.0;      // column resolution and the vote, slab by slab (with winding_ms)
  double winding_ms = 0.0;    // SweepSpec::winding: building the evaluator and deciding
  uint64_t winding_evaluations = 0;
  uint64_t winding_voxels = 0;  // voxels in leaking columns, decided by the winding number
  // The three axes were collected in one pass (SweepInput::together); dropped: their Y and Z
  // crossings passed the budget and were collected again in runs.
  bool together = false;
  bool together_dropped = false;
  bool early = false;  // the crossings were collected while the mesh was prepared
};

// The crossings and toggle buffers of one job, kept between jobs so that a warm backend does
// not map and fault them in again. Not thread-safe: one job at a time.
class SweepWorkspace {
 public:
  SweepWorkspace();
  ~SweepWorkspace();
  SweepWorkspace(const SweepWorkspace&) = delete;
  SweepWorkspace& operator=(const SweepWorkspace&) = delete;

  // Bytes the buffers hold now (their capacities), and the most they held during the last job
  // (large jobs free buffers as they finish with them).
  uint64_t bytes() const;
  uint64_t peak_bytes() const;
  // Frees the buffers when they hold more than `keep_bytes`: a worker keeps at most that much
  // between jobs.
  void Trim(uint64_t keep_bytes);

  struct Buffers;
  std::unique_ptr<Buffers> buffers;
};

// A job's column crossings of all three axes collected from the input mesh's triangles while
// the mesh is being prepared: the preparation is mostly one thread's work (5 of
// 2CylinderEngine's 14 ms at 256^3, the collection 5 on two threads), so the job's other
// threads collect meanwhile, and its first thread joins them once the prepared mesh has
// confirmed the job's window. Each crossing names its input triangle until the sweep learns the
// triangle's group (PreparedMesh::source_group): dropped triangles' crossings go then, and
// closed groups' are clipped to their boxes. The same voxels as collecting after the
// preparation (tests/gpu/cpu/crossing_sweep_test.cc).
class EarlyCrossings final : public EarlyCollection {
 public:
  // On `threads` threads (at least two) for the caller's `grid`, cropped to the input
  // positions' window when crop_to_mesh; the crossings go into `workspace` (its buffers for the
  // axes collected together). Gives up, collecting nothing more, once the Y and Z crossings
  // pass yz_budget (0: none).
  EarlyCrossings(const Mesh& mesh, const Grid& grid, bool crop_to_mesh, int subpixel_bits,
                 bool float_positions, unsigned threads, uint64_t yz_budget,
                 SweepWorkspace* workspace);
  ~EarlyCrossings();
  EarlyCrossings(const EarlyCrossings&) = delete;
  EarlyCrossings& operator=(const EarlyCrossings&) = delete;

  // As EarlyCollection says. Confirm: whether the prepared mesh's window is the one the
  // crossings are made on; if not, they stop.
  unsigned threads() const override;
  void Collect(unsigned thread, const CancelToken& cancel) override;
  bool Confirm(const VoxelBox* window) override;
  // Every triangle collected, on the confirmed window, within the budget: the sweep may take
  // the crossings.
  bool usable() const;
  // The ms thread 0 spent collecting after the preparation.
  double joined_ms() const;

  // Below this many input triangles a job collects after its preparation: handing the
  // collection to other threads costs more than it saves.
  static constexpr size_t kMinTriangles = kEarlyCrossingsMinTriangles;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// Hands every row of the voted solid to `sink` (slice_backend.h), on the sweep's threads:
// different x concurrently unless SweepSpec::ordered. CANCELLED or DEADLINE_EXCEEDED from the token,
// checked between axes and slab chunks.
Status SweepSolid(const SweepInput& input, const SweepSpec& spec, const CancelToken& cancel,
                  SweepWorkspace* workspace, const SolidRowSink& sink, SweepTimes* times);

// The winding vote for a solid made pass by pass and voted leak-aware (the GL backend's path:
// it hands the refinement to the CPU): the voxels of *solid in a leaking column of any axis
// (`leaks`: the axes' AxisVotes::leak masks, MakeColumnMask layout; empty when the axis did not
// leak) decided by the winding number, as SweepSolid with SweepSpec::winding decides them.
Status RefineSolidByWinding(const SweepInput& input, const std::array<const BitVolume*, 3>& leaks,
                            const CancelToken& cancel, BitVolume* solid, WindingCounts* counts);

}  // namespace voxel::gpu
