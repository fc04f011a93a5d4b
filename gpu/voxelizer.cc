#include "gpu/voxelizer.h"

#include <chrono>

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

// ORs an open pass into the axis: leaked columns only into `raw`.
void MergeOpenPass(int axis, const BitVolume& pass, const BitVolume& odd, AxisVotes* votes) {
  if (odd.Count() == 0) {
    votes->solid.OrWith(pass);
    if (votes->raw.word_count()) votes->raw.OrWith(pass);
    return;
  }
  if (!votes->raw.word_count()) votes->raw = votes->solid;
  if (!votes->leak.word_count()) votes->leak = BitVolume(odd.dims());
  votes->raw.OrWith(pass);
  votes->leak.OrWith(odd);
  const glm::uvec3 d = pass.dims();
  const size_t rw = pass.row_words();
  for (uint32_t x = 0; x < d.x; ++x)
    for (uint32_t z = 0; z < d.z; ++z) {
      const uint64_t* src = pass.Row(x, z);
      uint64_t* dst = votes->solid.Row(x, z);
      if (axis == 1) {
        if (!((odd.Row(x, 0)[z >> 6] >> (z & 63)) & 1u))
          for (size_t w = 0; w < rw; ++w) dst[w] |= src[w];
        continue;
      }
      const uint64_t* leak = odd.Row(axis == 0 ? z : x, 0);
      for (size_t w = 0; w < rw; ++w) dst[w] |= src[w] & ~leak[w];
    }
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

bool ColumnMaskBit(const BitVolume& mask, int axis, uint32_t x, uint32_t y, uint32_t z) {
  if (axis == 0) return mask.Get(z, y, 0);
  if (axis == 1) return mask.Get(x, z, 0);
  return mask.Get(x, y, 0);
}

Voxelizer::Voxelizer(std::unique_ptr<SliceBackend> backend) : backend_(std::move(backend)) {}
Voxelizer::~Voxelizer() = default;

StatusOr<VoxelizeResult> Voxelizer::Voxelize(const Mesh& mesh, const Grid& grid,
                                             const VoxelizeOptions& options,
                                             const CancelToken& cancel) const {
  const Clock::time_point start = Clock::now();
  VoxelizeResult result;
  VoxelizeStats& stats = result.stats;
  stats.backend = backend_->Name();

  PrepOptions prep_options;
  prep_options.grouping = GroupingFor(options);
  prep_options.join_tolerance = options.join_tolerance_voxels * grid.voxel_size;
  const PreparedMesh prepared = PrepareMesh(mesh, prep_options);
  const bool batching = options.batching && options.method != Method::kTraditional;
  const PassPlan plan = PlanPasses(prepared, grid, batching);
  stats.triangles_in = prepared.triangles_in;
  stats.triangles_dropped = prepared.dropped_degenerate + prepared.dropped_invalid;
  stats.components = prepared.components;
  stats.groups = uint32_t(prepared.groups.size());
  for (const Group& g : prepared.groups) stats.open_groups += g.closed ? 0 : 1;
  stats.stage_ms["prep"] = MsSince(start);

  RETURN_IF_ERROR(backend_->Begin(prepared, grid, plan));
  result.volume = BitVolume(grid.dims);

  if (options.mode != Mode::kSurface) {
    std::vector<int> axes;
    switch (options.method) {
      case Method::kAxisX: axes = {0}; break;
      case Method::kAxisY: axes = {1}; break;
      case Method::kAxisZ: axes = {2}; break;
      default: axes = {0, 1, 2};
    }
    std::array<AxisVotes, 3> votes;
    BitVolume scratch;
    const Clock::time_point draw_start = Clock::now();
    for (int axis : axes) {
      votes[axis].solid = BitVolume(grid.dims);
      // Closed passes first, straight into `solid`; open ones may then need `raw` as well.
      for (int open = 0; open < 2; ++open)
        for (uint32_t p = 0; p < plan.passes.size(); ++p) {
          if (plan.passes[p].open != bool(open)) continue;
          if (!open) {
            RETURN_IF_ERROR(backend_->RenderPass(axis, p, &votes[axis].solid, nullptr,
                                                 &stats.passes[axis], cancel));
            continue;
          }
          if (scratch.dims() != grid.dims) scratch = BitVolume(grid.dims);
          scratch.Clear();
          BitVolume odd = MakeColumnMask(axis, grid);
          RETURN_IF_ERROR(backend_->RenderPass(axis, p, &scratch, &odd, &stats.passes[axis], cancel));
          MergeOpenPass(axis, scratch, odd, &votes[axis]);
        }
    }
    const double readback_ms = backend_->TakeReadbackMs();
    stats.stage_ms["draw"] = MsSince(draw_start) - readback_ms;
    stats.stage_ms["readback"] = readback_ms;

    const Clock::time_point vote_start = Clock::now();
    if (axes.size() == 1) {
      const AxisVotes& v = votes[axes[0]];
      result.volume = v.raw.word_count() ? v.raw : v.solid;
    } else if (options.vote == Vote::kPlain) {
      VotePlain(votes, &result.volume);
    } else {
      VoteLeakAware(votes, &result.volume);
    }
    stats.stage_ms["vote"] = MsSince(vote_start);
  }

  if (options.mode != Mode::kSolid) {
    const Clock::time_point surface_start = Clock::now();
    RETURN_IF_ERROR(backend_->RenderSurface(&result.volume, cancel));
    stats.stage_ms["surface"] = MsSince(surface_start) - backend_->TakeReadbackMs();
  }
  stats.solid_voxels = result.volume.Count();
  stats.stage_ms["total"] = MsSince(start);
  return result;
}

}  // namespace voxel::gpu
