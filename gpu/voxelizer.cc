#include "gpu/voxelizer.h"

#include <algorithm>
#include <chrono>
#include <string>
#include <thread>

#include <glm/common.hpp>

#include "gpu/grid_space.h"
#include "gpu/host_winding.h"
#include "gpu/parallel_for.h"
#include "gpu/pass_plan.h"
#include "gpu/slice_backend.h"
#include "gpu/vote.h"

namespace voxel::gpu {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

Grouping GroupingFor(const VoxelizeOptions& options) {
  return options.method == Method::kTraditional ? Grouping::kSingle : options.grouping;
}

// The job's window of the grid (pass_plan.h JobWindow) for the prepared mesh.
VoxelBox PreparedWindow(const PreparedMesh& mesh, const Grid& grid) {
  Box3 bounds;
  for (const Group& g : mesh.groups) bounds.Extend(g.bounds);
  return JobWindow(bounds, grid);
}

}  // namespace

Status CancelToken::Check() const {
  if (cancelled_.load(std::memory_order_relaxed)) return Cancelled("job cancelled");
  if (deadline_ && Clock::now() > *deadline_) return DeadlineExceeded("job deadline passed");
  return Status::Ok();
}

BitVolume MakeColumnMask(int axis, const Grid& grid) {
  const glm::uvec3 d = grid.dims;
  if (axis == 0) return BitVolume({d.z, d.y, 1});
  if (axis == 1) return BitVolume({d.x, d.z, 1});
  return BitVolume({d.x, d.y, 1});
}

struct Voxelizer::Workspace {
  std::array<AxisVotes, 3> votes;
  BitVolume exits, entries;
};

Voxelizer::Voxelizer(std::unique_ptr<SliceBackend> backend)
    : backend_(std::move(backend)), workspace_(std::make_unique<Workspace>()) {}
Voxelizer::~Voxelizer() = default;

namespace {
uint64_t VolumeBytes(const BitVolume& v) { return uint64_t(v.word_count()) * sizeof(uint64_t); }
}  // namespace

uint64_t Voxelizer::WorkspaceBytes() const {
  uint64_t bytes = VolumeBytes(workspace_->exits) + VolumeBytes(workspace_->entries);
  for (const AxisVotes& v : workspace_->votes)
    bytes += VolumeBytes(v.solid) + VolumeBytes(v.leak) + VolumeBytes(v.full) + VolumeBytes(v.half);
  return bytes;
}

uint64_t Voxelizer::KeptBytes() const { return WorkspaceBytes() + backend_->KeptBytes(); }

void Voxelizer::TrimKept(uint64_t keep_bytes) {
  if (KeptBytes() <= keep_bytes) return;
  // The volumes go when they would take over half the bound; the backend keeps what is left.
  if (WorkspaceBytes() > keep_bytes / 2) *workspace_ = Workspace();
  backend_->Trim(keep_bytes - std::min(keep_bytes, WorkspaceBytes()));
}

StatusOr<VoxelizeResult> Voxelizer::Voxelize(const Mesh& mesh, const Grid& grid,
                                             const VoxelizeOptions& options,
                                             const CancelToken& cancel) const {
  VoxelizeResult result;
  ASSIGN_OR_RETURN(result.stats,
                   Run(mesh, grid, options, cancel, &result.volume, nullptr, nullptr));
  return result;
}

StatusOr<VoxelizeStats> Voxelizer::VoxelizeSlabs(const Mesh& mesh, const Grid& grid,
                                                 const VoxelizeOptions& options,
                                                 const CancelToken& cancel,
                                                 const SlabSink& sink,
                                                 const SlabStart& start) const {
  return Run(mesh, grid, options, cancel, nullptr, &sink, start ? &start : nullptr);
}

namespace {

// Hands the x slabs [x_begin, x_end) of `volume` (of dims `d`; null: all empty) to the sink in
// order, counting their voxels.
Status EmitSlabs(const BitVolume* volume, glm::uvec3 d, uint32_t x_begin, uint32_t x_end,
                 const SlabSink& sink, uint64_t* solid) {
  BitVolume slab(glm::uvec3(1, d.y, d.z));
  for (uint32_t x = x_begin; x < x_end; ++x) {
    if (volume != nullptr) {
      std::copy(volume->Row(x, 0), volume->Row(x, 0) + size_t(d.z) * volume->row_words(), slab.data());
      *solid += slab.Count();
    }
    RETURN_IF_ERROR(sink(x, slab));
  }
  return Status::Ok();
}

}  // namespace

StatusOr<VoxelizeStats> Voxelizer::Run(const Mesh& mesh, const Grid& grid,
                                       const VoxelizeOptions& options, const CancelToken& cancel,
                                       BitVolume* volume_out, const SlabSink* given_slabs,
                                       const SlabStart* slab_start) const {
  const Clock::time_point start = Clock::now();
  VoxelizeResult result;
  VoxelizeStats& stats = result.stats;
  // The caller's sink, preceded once by its start hook.
  bool started = false;
  const SlabSink started_sink = [&](uint32_t x, const BitVolume& slab) -> Status {
    if (!started && slab_start != nullptr) RETURN_IF_ERROR((*slab_start)(stats));
    started = true;
    return (*given_slabs)(x, slab);
  };
  const SlabSink* slabs = given_slabs != nullptr ? &started_sink : nullptr;
  stats.backend = backend_->Name();
  // The slabs made: [x_begin, x_end) of the caller's grid.
  const uint32_t x_begin = std::min(options.x_begin, grid.dims.x);
  const uint32_t x_end = std::min(options.x_end, grid.dims.x);
  if (x_begin >= x_end)
    return InvalidArgument("x range [" + std::to_string(options.x_begin) + ", " +
                           std::to_string(options.x_end) + ") holds no slab of a grid " +
                           std::to_string(grid.dims.x) + " slabs long");
  const bool whole_range = x_begin == 0 && x_end == grid.dims.x;

  PrepOptions prep_options;
  prep_options.grouping = GroupingFor(options);
  prep_options.join_tolerance = options.join_tolerance_voxels * grid.voxel_size;
  prep_options.threads = std::max(1u, std::thread::hardware_concurrency());
  prep_options.stop = [&cancel] { return !cancel.Check().ok(); };
  // A whole-solid backend may collect a solid job's crossings from the input mesh on its other
  // threads while this one prepares the mesh (the preparation is mostly one thread's work); the
  // preparation then keeps to this thread and names each input triangle's group.
  const bool three_axes = options.method == Method::kGrouped || options.method == Method::kTraditional;
  EarlyCollection* early =
      backend_->RendersWholeSolid() && options.mode == Mode::kSolid && three_axes &&
              options.vote != Vote::kWinding && whole_range
          ? backend_->StartEarlyCrossings(mesh, grid, options.crop_to_mesh)
          : nullptr;
  // The backend forgets the collection (and the input mesh it reads) on every way out.
  struct EndEarly {
    SliceBackend* backend;
    bool started;
    ~EndEarly() {
      if (started) backend->End();
    }
  } end_early{backend_.get(), early != nullptr};
  PreparedMesh prepared;
  double prep_ms = 0.0;
  if (early == nullptr) {
    prepared = PrepareMesh(mesh, prep_options);
  } else {
    prep_options.threads = 1;
    prep_options.source_groups = true;
    ParallelForChunks(early->threads(), early->threads(), 1, [&](size_t thread, size_t, size_t) {
      if (thread > 0) {
        early->Collect(unsigned(thread), cancel);
        return;
      }
      prepared = PrepareMesh(mesh, prep_options);
      prep_ms = MsSince(start);
      const VoxelBox window = options.crop_to_mesh ? PreparedWindow(prepared, grid)
                                                   : VoxelBox{glm::uvec3(0), grid.dims};
      if (early->Confirm(prepared.stopped ? nullptr : &window)) early->Collect(0, cancel);
    });
  }
  if (prepared.stopped) {
    Status why = cancel.Check();
    return why.ok() ? Cancelled("job stopped during the mesh preparation") : why;
  }
  const bool batching = options.batching && options.method != Method::kTraditional;
  // The job runs on the window of the grid that the mesh can reach, so a cubic or padded grid
  // costs what the mesh's own box costs; the rest of the volume stays empty.
  VoxelBox window{glm::uvec3(0), grid.dims};
  if (options.crop_to_mesh) window = PreparedWindow(prepared, grid);
  const Grid full_grid = grid;  // what the caller gets back
  Grid job_grid = grid;
  job_grid.offset += window.lo;
  job_grid.dims = window.hi - window.lo;
  const bool cropped = job_grid.dims != grid.dims;
  const PassPlan plan = PlanPasses(prepared, job_grid, batching);
  stats.triangles_in = prepared.triangles_in;
  stats.triangles_dropped = prepared.dropped_degenerate + prepared.dropped_invalid;
  stats.components = prepared.components;
  stats.groups = uint32_t(prepared.groups.size());
  for (const Group& g : prepared.groups) stats.open_groups += g.closed ? 0 : 1;
  // With early crossings, the preparation's own time (the collection beside it is drawing).
  stats.stage_ms["prep"] = early != nullptr ? prep_ms : MsSince(start);
  if (job_grid.VoxelCount() == 0) {  // no triangle reaches the grid
    if (slabs != nullptr) {
      RETURN_IF_ERROR(EmitSlabs(nullptr, full_grid.dims, x_begin, x_end, *slabs, &stats.solid_voxels));
    } else {
      *volume_out = BitVolume(full_grid.dims);
    }
    stats.stage_ms["total"] = MsSince(start);
    return stats;
  }
  RETURN_IF_ERROR(backend_->Begin(prepared, job_grid, plan));
  // `prepared` and `plan` die with this call: the backend forgets them on every way out.
  struct EndJob {
    SliceBackend* backend;
    ~EndJob() { backend->End(); }
  } end_job{backend_.get()};
  // A whole-solid backend writes a solid job straight into the caller's volume, or slab by slab
  // into the slab sink; otherwise the window's volume is made, then placed or handed on.
  const bool in_place = backend_->RendersWholeSolid() && options.mode == Mode::kSolid;
  const bool streamed = in_place && slabs != nullptr;
  BitVolume cropped_volume;
  BitVolume& volume = cropped && !in_place ? cropped_volume : result.volume;
  if (!streamed) volume = BitVolume(in_place ? full_grid.dims : job_grid.dims);
  // Streamed: the window's rows arrive in order; each full slab is assembled, empty slabs
  // outside the window are handed on as they are passed.
  BitVolume slab(glm::uvec3(1, full_grid.dims.y, full_grid.dims.z));
  uint32_t slabs_done = x_begin;
  Status slab_status;
  auto emit_empty_until = [&](uint32_t x) {
    for (; slabs_done < x && slab_status.ok(); ++slabs_done) {
      slab.Clear();
      slab_status = (*slabs)(slabs_done, slab);
    }
  };
  const size_t row_words = (size_t(job_grid.dims.y) + 63) / 64;
  const glm::uvec3 at = in_place ? window.lo : glm::uvec3(0);  // of the window in `volume`
  const SolidRowSink row_sink = [&](uint32_t x, uint32_t z, const uint64_t* bits) {
    if (!streamed) {
      volume.OrRowAt(at.x + x, at.z + z, at.y, bits, row_words);
      return;
    }
    if (!slab_status.ok()) return;
    if (z == 0) {
      emit_empty_until(window.lo.x + x);
      slab.Clear();
    }
    slab.OrRowAt(0, window.lo.z + z, window.lo.y, bits, row_words);
    if (z + 1 == job_grid.dims.z && slab_status.ok()) {
      stats.solid_voxels += slab.Count();
      slab_status = (*slabs)(slabs_done++, slab);
    }
  };

  if (options.mode != Mode::kSurface) {
    std::vector<int> axes;
    switch (options.method) {
      case Method::kAxisX: axes = {0}; break;
      case Method::kAxisY: axes = {1}; break;
      case Method::kAxisZ: axes = {2}; break;
      default: axes = {0, 1, 2};
    }
    // The plain vote and single axes take every group's parity as it is; the leak-aware vote
    // needs open groups drawn as exits and entries separately to see leaks and their sign.
    const bool leak_aware = axes.size() == 3 && options.vote != Vote::kPlain;
    const bool winding = axes.size() == 3 && options.vote == Vote::kWinding;
    WindingCounts winding_counts;
    if (backend_->RendersWholeSolid()) {
      std::array<bool, 3> drawn{false, false, false};
      for (int axis : axes) drawn[axis] = true;
      // The range in the window's slabs (the sweep still counts the X crossings before it).
      const uint32_t lo = window.lo.x;
      const uint32_t window_begin = std::clamp(x_begin, lo, window.hi.x) - lo;
      const uint32_t window_end = std::clamp(x_end, lo, window.hi.x) - lo;
      const SolidVote vote = winding ? SolidVote::kWinding
                             : leak_aware ? SolidVote::kLeakAware : SolidVote::kPlain;
      const Status rendered = backend_->RenderSolid(drawn, vote, row_sink, streamed,
                                                    window_begin, window_end, &stats.passes,
                                                    &stats.stage_ms, &winding_counts, cancel);
      // The sink's error stopped the job, whatever the sweep saw after it (e.g. the
      // cancellation the sink's caller then made).
      RETURN_IF_ERROR(slab_status);
      RETURN_IF_ERROR(rendered);
    } else {
      std::array<AxisVotes, 3>& votes = workspace_->votes;
      BitVolume& exits = workspace_->exits;
      BitVolume& entries = workspace_->entries;
      const Clock::time_point draw_start = Clock::now();
      for (int axis : axes) {
        votes[axis].Reset(job_grid.dims);
        bool solid_is_zero = true;  // until the first pass lands in it
        for (uint32_t p = 0; p < plan.passes.size(); ++p) {
          if (!leak_aware || !plan.passes[p].open) {
            PassOutput out;
            out.parity = &votes[axis].solid;
            out.outputs_zero = solid_is_zero;
            solid_is_zero = false;
            RETURN_IF_ERROR(backend_->RenderPass(axis, p, out, &stats.passes[axis], cancel));
            continue;
          }
          if (exits.dims() != job_grid.dims) exits = entries = BitVolume(job_grid.dims);
          exits.Clear();
          entries.Clear();
          BitVolume odd_exits = MakeColumnMask(axis, job_grid), odd_entries = MakeColumnMask(axis, job_grid);
          const PassOutput out{&exits, &odd_exits, &entries, &odd_entries, /*outputs_zero=*/true};
          RETURN_IF_ERROR(backend_->RenderPass(axis, p, out, &stats.passes[axis], cancel));
          AccumulateOpenPass(axis, exits, entries, odd_exits, odd_entries, &votes[axis]);
          solid_is_zero = false;
        }
      }
      const double readback_ms = backend_->TakeReadbackMs();
      stats.stage_ms["draw"] = MsSince(draw_start) - readback_ms;
      stats.stage_ms["readback"] = readback_ms;

      const Clock::time_point vote_start = Clock::now();
      if (axes.size() == 1) {
        volume = votes[axes[0]].solid;
      } else if (!leak_aware) {
        VotePlain(votes, &volume);
      } else {
        VoteLeakAware(votes, &volume);
      }
      stats.stage_ms["vote"] = MsSince(vote_start);
      if (winding) {
        // The backend's slicemaps do not carry crossing counts: the CPU refines (stage
        // "winding"), rasterizing the Y columns as the backend does.
        const Clock::time_point winding_start = Clock::now();
        const std::array<const BitVolume*, 3> leaks{
            votes[0].leaked ? &votes[0].leak : nullptr, votes[1].leaked ? &votes[1].leak : nullptr,
            votes[2].leaked ? &votes[2].leak : nullptr};
        RETURN_IF_ERROR(RefineSolidOnHost(prepared, plan, job_grid, backend_->ExactGeometry(), leaks,
                                          cancel, &volume, &winding_counts));
        stats.stage_ms["winding"] = MsSince(winding_start);
      }
    }
    stats.winding_evaluations = winding_counts.evaluations;
    stats.winding_voxels = winding_counts.voxels;
  }

  if (options.mode != Mode::kSolid) {
    const Clock::time_point surface_start = Clock::now();
    RETURN_IF_ERROR(backend_->RenderSurface(&volume, cancel));
    stats.stage_ms["surface"] = MsSince(surface_start) - backend_->TakeReadbackMs();
  }
  if (cropped && !in_place) {
    result.volume = BitVolume(full_grid.dims);
    result.volume.OrAt(cropped_volume, window.lo);
  }
  if (!whole_range && !streamed) {  // made whole (or in place but not swept to a range)
    for (uint32_t x = 0; x < full_grid.dims.x; ++x)
      if (x < x_begin || x >= x_end)
        std::fill_n(result.volume.Row(x, 0), size_t(full_grid.dims.z) * result.volume.row_words(), 0);
  }
  if (streamed) {
    emit_empty_until(x_end);
    RETURN_IF_ERROR(slab_status);
  } else if (slabs != nullptr) {
    RETURN_IF_ERROR(EmitSlabs(&result.volume, full_grid.dims, x_begin, x_end, *slabs, &stats.solid_voxels));
  } else {
    stats.solid_voxels = result.volume.Count();
    *volume_out = std::move(result.volume);
  }
  stats.readback_bytes = backend_->TakeReadbackBytes();
  stats.stage_ms["total"] = MsSince(start);
  return stats;
}

}  // namespace voxel::gpu
