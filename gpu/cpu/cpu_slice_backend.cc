#include "gpu/cpu/cpu_slice_backend.h"

#include <atomic>
#include <cmath>
#include <thread>

#include "gpu/cpu/column_raster.h"
#include "gpu/grid_space.h"
#include "gpu/parallel_for.h"
#include "gpu/cpu/cpu_surface.h"
#include "gpu/voxelizer.h"

namespace voxel::gpu {
namespace {

void ToggleBit(uint64_t* words, uint64_t bit) {
  std::atomic_ref<uint64_t>(words[bit >> 6]).fetch_xor(uint64_t(1) << (bit & 63),
                                                       std::memory_order_relaxed);
}

// Bit index of voxel (x, y, z) in a BitVolume's word array.
uint64_t VoxelBit(const BitVolume& v, uint32_t x, uint32_t y, uint32_t z) {
  return (uint64_t(x) * v.dims().z + z) * v.row_words() * 64 + y;
}

glm::uvec3 FromFrame(int axis, uint32_t i, uint32_t j, uint32_t k) {
  const auto frame = AxisFrame(axis);
  glm::uvec3 p;
  p[frame[0]] = i;
  p[frame[1]] = j;
  p[frame[2]] = k;
  return p;
}

// Turns per-column toggles into parity: a running XOR along the axis.
void PrefixXor(int axis, BitVolume* v, unsigned threads) {
  const glm::uvec3 d = v->dims();
  const size_t rw = v->row_words();
  if (axis == 1) {
    const uint64_t last_mask = v->LastWordMask();
    ParallelFor(v->row_count(), threads, [&](size_t b, size_t e) {
      for (size_t r = b; r < e; ++r) {
        uint64_t* row = v->data() + r * rw;
        uint64_t carry = 0;
        for (size_t w = 0; w < rw; ++w) {
          uint64_t x = row[w];
          x ^= x << 1; x ^= x << 2; x ^= x << 4; x ^= x << 8; x ^= x << 16; x ^= x << 32;
          x ^= carry;
          carry = (x >> 63) ? ~uint64_t(0) : 0;
          row[w] = x;
        }
        row[rw - 1] &= last_mask;
      }
    });
  } else if (axis == 2) {
    ParallelFor(d.x, threads, [&](size_t b, size_t e) {
      for (size_t x = b; x < e; ++x)
        for (uint32_t z = 1; z < d.z; ++z) {
          uint64_t* row = v->Row(uint32_t(x), z);
          const uint64_t* prev = v->Row(uint32_t(x), z - 1);
          for (size_t w = 0; w < rw; ++w) row[w] ^= prev[w];
        }
    });
  } else {
    ParallelFor(d.z, threads, [&](size_t b, size_t e) {
      for (uint32_t x = 1; x < d.x; ++x)
        for (size_t z = b; z < e; ++z) {
          uint64_t* row = v->Row(x, uint32_t(z));
          const uint64_t* prev = v->Row(x - 1, uint32_t(z));
          for (size_t w = 0; w < rw; ++w) row[w] ^= prev[w];
        }
    });
  }
}

}  // namespace

CpuSliceBackend::CpuSliceBackend(unsigned threads, CpuPrecision precision)
    : threads_(threads ? threads : std::max(1u, std::thread::hardware_concurrency())),
      precision_(precision) {}

EarlyCollection* CpuSliceBackend::StartEarlyCrossings(const Mesh& mesh, const Grid& grid,
                                                      bool crop_to_mesh) {
  early_.reset();
  const bool big = mesh.triangles.size() >= EarlyCrossings::kMinTriangles;
  if (!sweep_ || threads_ < 2 || tie_sink_ != nullptr || early_mode_ == Early::kNever ||
      together_ == SweepInput::Together::kNever ||
      (early_mode_ == Early::kAuto && !big) || mesh.triangles.size() >= (size_t(1) << 31))
    return nullptr;
  early_ = std::make_unique<EarlyCrossings>(
      mesh, grid, crop_to_mesh,
      precision_ == CpuPrecision::kExact ? kExactSubpixelBits : kGlSubpixelBits,
      precision_ == CpuPrecision::kGlCompatible, threads_, run_crossings_, sweep_workspace_.get());
  return early_.get();
}

Status CpuSliceBackend::Begin(const PreparedMesh& mesh, const Grid& grid, const PassPlan& plan) {
  mesh_ = &mesh;
  plan_ = &plan;
  grid_ = grid;
  if (precision_ == CpuPrecision::kExact) {
    positions_ = GridPositionsExact(mesh, grid);
  } else {
    const std::vector<glm::vec3> rounded = GridPositions(mesh, grid);
    positions_.assign(rounded.begin(), rounded.end());
  }
  // The pass-by-pass scratch volumes are made when a pass needs them (RenderPass); a sweep job
  // holds no volume of the grid, so none is kept from an earlier job either.
  if (sweep_) diff_ = diff_entries_ = BitVolume();
  return Status::Ok();
}

Status CpuSliceBackend::RenderPass(int axis, uint32_t pass_index, const PassOutput& out,
                                   uint32_t* draws, const CancelToken& cancel) {
  if (mesh_ == nullptr) return FailedPrecondition("cpu backend: no job; call Begin first");
  RETURN_IF_ERROR(cancel.Check());
  const Pass& pass = plan_->passes[pass_index];
  const auto frame = AxisFrame(axis);
  const glm::uvec3 dims = grid_.dims;
  const uint32_t nu = dims[frame[0]], nv = dims[frame[1]], n = dims[frame[2]];
  const bool split = out.entries != nullptr;
  // Toggles go straight into zeroed outputs; otherwise into scratch that is ORed in at the end.
  if (!out.outputs_zero && diff_.dims() != dims) diff_ = BitVolume(dims);
  BitVolume& diff_all = out.outputs_zero ? *out.parity : diff_;
  BitVolume* diff_back = nullptr;
  if (!out.outputs_zero) diff_.Clear();
  if (split) {
    if (out.outputs_zero) {
      diff_back = out.entries;
    } else {
      if (diff_entries_.dims() != dims) diff_entries_ = BitVolume(dims);
      diff_entries_.Clear();
      diff_back = &diff_entries_;
    }
  }
  for (uint32_t g : pass.groups) {
    const Group& group = mesh_->groups[g];
    const VoxelBox& box = plan_->boxes[g];
    const uint32_t lo = pass.open ? 0 : box.lo[frame[2]];
    const uint32_t hi = pass.open ? n : box.hi[frame[2]];
    ParallelFor(group.triangle_count, threads_, [&](size_t b, size_t e) {
      for (size_t t = group.first_triangle + b; t < group.first_triangle + e; ++t) {
        const glm::uvec3 tri = mesh_->triangles[t];
        const glm::dvec3 p[3] = {positions_[tri[0]], positions_[tri[1]], positions_[tri[2]]};
        const int bits = precision_ == CpuPrecision::kExact ? kExactSubpixelBits : kGlSubpixelBits;
        RasterizeColumns(axis, p, bits, nu, nv, [&](const ColumnHit& hit, bool covered) {
          if (tie_sink_) MarkNearTies(axis, hit, covered, n, tie_sink_);
          if (!covered) return;
          const bool to_entries = split && !hit.front;
          BitVolume* odd_columns = to_entries ? out.odd_entries : out.odd;
          BitVolume& diff = to_entries ? *diff_back : diff_all;
          if (pass.open && odd_columns) {
            const glm::uvec3 c = FromFrame(axis, hit.i, hit.j, 0);
            const uint32_t row = axis == 0 ? c.z : c.x;
            const uint32_t bit = axis == 1 ? c.z : c.y;
            ToggleBit(odd_columns->data(), uint64_t(row) * odd_columns->row_words() * 64 + bit);
          }
          const uint32_t k0 = FirstToggledVoxel(hit.depth, lo, hi);
          if (k0 >= hi) return;
          const glm::uvec3 c0 = FromFrame(axis, hit.i, hit.j, k0);
          ToggleBit(diff.data(), VoxelBit(diff, c0.x, c0.y, c0.z));
          if (hi < n) {
            const glm::uvec3 c1 = FromFrame(axis, hit.i, hit.j, hi);
            ToggleBit(diff.data(), VoxelBit(diff, c1.x, c1.y, c1.z));
          }
        });
      }
    });
  }
  if (draws) ++*draws;  // one "draw" per pass: the CPU needs no bit ranges or tiles
  PrefixXor(axis, &diff_all, threads_);
  if (!out.outputs_zero) out.parity->OrWith(diff_);
  if (split) {
    PrefixXor(axis, diff_back, threads_);
    if (!out.outputs_zero) out.entries->OrWith(diff_entries_);
  }
  return Status::Ok();
}

Status CpuSliceBackend::RenderSolid(const std::array<bool, 3>& axes, SolidVote vote,
                                    const SolidRowSink& rows, bool ordered, uint32_t x_begin,
                                    uint32_t x_end, std::array<uint32_t, 3>* draws,
                                    std::map<std::string, double>* stage_ms,
                                    WindingCounts* winding, const CancelToken& cancel) {
  if (mesh_ == nullptr) return FailedPrecondition("cpu backend: no job; call Begin first");
  SweepInput input;
  input.mesh = mesh_;
  input.plan = plan_;
  input.positions = &positions_;
  input.subpixel_bits = precision_ == CpuPrecision::kExact ? kExactSubpixelBits : kGlSubpixelBits;
  input.grid = grid_;
  input.threads = threads_;
  input.tie_sink = tie_sink_;
  input.run_crossings = run_crossings_;
  input.together = together_;
  input.column_rows = column_rows_;
  if (early_ && early_->usable()) input.early = early_.get();
  SweepSpec spec;
  spec.axes = axes;
  spec.leak_aware = vote != SolidVote::kPlain;
  spec.winding = vote == SolidVote::kWinding;
  spec.ordered = ordered;
  spec.x_begin = x_begin;
  spec.x_end = x_end;
  // Counted before the sweep: a streaming caller reports them before the first row.
  for (int axis = 0; axis < 3; ++axis)
    if (axes[axis]) (*draws)[axis] += uint32_t(plan_->passes.size());
  SweepTimes times;
  const Status swept = SweepSolid(input, spec, cancel, sweep_workspace_.get(), rows, &times);
  last_sweep_bytes_ = sweep_workspace_->peak_bytes();
  last_sweep_together_ = {times.together, times.together_dropped};
  last_sweep_early_ = times.early;
  // Warm buffers make the next job's sweep faster, but a huge grid's are given back.
  sweep_workspace_->Trim(kKeptSweepBytes);
  RETURN_IF_ERROR(swept);
  // The stages keep the pass-by-pass names: drawing is collecting the crossings, and resolving
  // the columns is where the vote happens.
  (*stage_ms)["draw"] = times.crossings_ms + (input.early ? input.early->joined_ms() : 0.0);
  (*stage_ms)["readback"] = 0.0;
  (*stage_ms)["vote"] = times.sweep_ms - times.winding_ms;
  if (spec.winding) (*stage_ms)["winding"] = times.winding_ms;
  winding->evaluations += times.winding_evaluations;
  winding->voxels += times.winding_voxels;
  return Status::Ok();
}

uint64_t CpuSliceBackend::ScratchBytes() const {
  return (diff_.word_count() + diff_entries_.word_count()) * sizeof(uint64_t);
}

uint64_t CpuSliceBackend::KeptBytes() const { return sweep_workspace_->bytes() + ScratchBytes(); }

void CpuSliceBackend::Trim(uint64_t keep_bytes) {
  if (KeptBytes() <= keep_bytes) return;
  if (ScratchBytes() > keep_bytes / 2) diff_ = diff_entries_ = BitVolume();
  sweep_workspace_->Trim(keep_bytes - std::min(keep_bytes, ScratchBytes()));
}

Status CpuSliceBackend::RenderSurface(BitVolume* surface, const CancelToken& cancel) {
  if (mesh_ == nullptr) return FailedPrecondition("cpu backend: no job; call Begin first");
  RETURN_IF_ERROR(cancel.Check());
  return SurfaceVoxelsCpu(positions_, mesh_->triangles, threads_, surface, tie_sink_, cancel);
}

}  // namespace voxel::gpu
