// The engine's interface: a mesh and a grid in, a bit-packed solid (and/or surface) volume out.
//
// Pipeline: PrepareMesh (weld, groups) -> PlanPasses (batching) -> per axis, every pass's parity
// slicemap (SliceBackend: GL or CPU, same rules) -> per axis OR -> 2-of-3 vote -> optional
// surface OR. gpu/ never includes gRPC or protobuf; callers convert at their boundary.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/mesh.h"
#include "common/status.h"
#include "gpu/mesh_prep.h"

namespace voxel::gpu {

enum class Method { kGrouped, kTraditional, kAxisX, kAxisY, kAxisZ };
enum class Mode { kSolid, kSurface, kSolidAndSurface };
enum class Vote {
  // The leak-aware vote, except where some axis's column leaks: there the generalized winding
  // number of the mesh decides (w >= 1/2), evaluated only where it can change the answer
  // (gpu/winding/winding_refiner.h). Without a leaking column, the leak-aware voxels exactly.
  kWinding,
  kLeakAware,  // a group whose column crosses its surface an odd number of times abstains there
  kPlain,      // the paper: 2 of 3 axes, every group always votes
};

struct VoxelizeOptions {
  Method method = Method::kGrouped;
  Mode mode = Mode::kSolid;
  Vote vote = Vote::kLeakAware;
  bool batching = true;
  // kGrouped only: kAdaptive (default) or kComponents (the paper's plain grouping).
  Grouping grouping = Grouping::kAdaptive;
  // Open pieces whose boundaries come this close (in voxels) are joined into one group.
  double join_tolerance_voxels = 0.25;
  // Run on the window of the grid that the mesh reaches (its voxel box and one voxel more),
  // the rest empty; false runs on the whole grid (the same voxels inside the mesh's box; beyond
  // it open parts' parity can reach the grid's end under the plain vote and single axes).
  bool crop_to_mesh = true;
  // Only the x slabs [x_begin, x_end) of the grid are made (x_end clamped to the grid): the
  // sink of VoxelizeSlabs gets those slabs alone, with their grid x, and Voxelize's volume is
  // empty outside them. Their voxels are those of the whole job (a range of a split job).
  uint32_t x_begin = 0;
  uint32_t x_end = UINT32_MAX;
};

// Cancellation and deadline for one job; checked between passes and bit ranges.
class CancelToken {
 public:
  CancelToken() = default;
  explicit CancelToken(std::chrono::steady_clock::time_point deadline) : deadline_(deadline) {}
  void Cancel() { cancelled_.store(true, std::memory_order_relaxed); }
  // OK, or CANCELLED / DEADLINE_EXCEEDED.
  Status Check() const;

 private:
  std::atomic<bool> cancelled_{false};
  std::optional<std::chrono::steady_clock::time_point> deadline_;
};

struct VoxelizeStats {
  uint32_t triangles_in = 0;
  uint32_t triangles_dropped = 0;
  uint32_t components = 0;  // connected components before adaptive joining
  uint32_t groups = 0;
  uint32_t open_groups = 0;
  std::array<uint32_t, 3> passes{0, 0, 0};  // draws per axis, counting bit ranges and tiles
  uint64_t solid_voxels = 0;
  // Vote::kWinding: winding numbers evaluated (0 when no column leaked), and the voxels they
  // decided (those in a leaking column).
  uint64_t winding_evaluations = 0;
  uint64_t winding_voxels = 0;
  // Bytes read from the device to the host (the GL backend; 0 on the CPU): one output volume
  // when the vote runs on the device, every pass's slicemaps when it runs on the host.
  uint64_t readback_bytes = 0;
  std::map<std::string, double> stage_ms;   // prep, draw, readback, vote, surface, total
  std::string backend;                      // "gl: <renderer>" or "cpu"
};

// The most grid-sized bit volumes one job holds at once (per-axis parities and solids, exits,
// entries, leak estimates, the result, the surface), with room for allocator slack. The one
// statement of the engine's working set: admission (server/job_queue.cc) and the limits in
// docs/engine.md use it.
inline constexpr uint64_t kMaxVolumesPerJob = 12;

// Bytes of the bit volumes a job over `grid` holds at most.
inline uint64_t JobVolumeBytes(const Grid& grid) {
  return (grid.VoxelCount() + 7) / 8 * kMaxVolumesPerJob;
}

// What a worker's engine keeps between jobs at most when it runs in a server (TrimKept).
inline constexpr uint64_t kWorkerKeptBytes = uint64_t(256) << 20;

struct VoxelizeResult {
  BitVolume volume;
  VoxelizeStats stats;
};

// Takes a job's volume one x slab at a time, x = x_begin, ... in order (0, 1, ... unless the
// options ask for a range): slab x of the grid as a
// BitVolume of dims (1, ny, nz), valid during the call only. An error stops the job.
using SlabSink = std::function<Status(uint32_t x, const BitVolume& slab)>;
// Called once, just before the first slab, with the job's stats as known then: triangles,
// groups and passes are final; solid_voxels and the times of the stages still running are not.
// An error stops the job.
using SlabStart = std::function<Status(const VoxelizeStats& so_far)>;

// One per-axis rendering engine. Implementations: GlSliceBackend (gpu/gl/gl_slice_backend.h) and
// CpuSliceBackend (gpu/cpu/cpu_slice_backend.h). Not thread-safe: one job at a time per instance.
class SliceBackend;

// Runs jobs on one backend, one job at a time (it is not thread-safe: give each worker its own).
class Voxelizer {
 public:
  explicit Voxelizer(std::unique_ptr<SliceBackend> backend);
  ~Voxelizer();
  Voxelizer(const Voxelizer&) = delete;
  Voxelizer& operator=(const Voxelizer&) = delete;

  StatusOr<VoxelizeResult> Voxelize(const Mesh& mesh, const Grid& grid,
                                    const VoxelizeOptions& options,
                                    const CancelToken& cancel) const;
  // The same job, its volume handed to `sink` slab by slab instead of returned. With a backend
  // that renders the whole solid (the CPU sweep) and Mode::kSolid, slabs leave as they are made
  // and no volume of the grid is held; otherwise the volume is made first. The sink's error,
  // if any, is the job's. `start`, when set, sees the stats before the first slab.
  StatusOr<VoxelizeStats> VoxelizeSlabs(const Mesh& mesh, const Grid& grid,
                                        const VoxelizeOptions& options, const CancelToken& cancel,
                                        const SlabSink& sink,
                                        const SlabStart& start = nullptr) const;
  SliceBackend& backend() const { return *backend_; }

  // What this engine keeps between jobs (its pass-by-pass volumes and the backend's buffers),
  // and Trim to at most `keep_bytes` of it: a server counts workers' kept memory in its budget.
  uint64_t KeptBytes() const;
  void TrimKept(uint64_t keep_bytes);

 private:
  struct Workspace;
  uint64_t WorkspaceBytes() const;
  // Voxelize into *volume_out, or, when `slabs` is set, hand the slabs to it.
  StatusOr<VoxelizeStats> Run(const Mesh& mesh, const Grid& grid, const VoxelizeOptions& options,
                              const CancelToken& cancel, BitVolume* volume_out,
                              const SlabSink* slabs, const SlabStart* start) const;
  std::unique_ptr<SliceBackend> backend_;
  std::unique_ptr<Workspace> workspace_;  // per-axis volumes reused across jobs
};

}  // namespace voxel::gpu
