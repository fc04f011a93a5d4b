// The CPU reference: the rules of slice_backend.h evaluated with exact integer coverage tests
// and double-precision depths. It is the oracle the GL backend is tested against and the
// fallback when no EGL device exists. Multithreaded over triangles and rows.
#pragma once

#include <memory>
#include <utility>
#include <vector>

#include "gpu/cpu/crossing_sweep.h"
#include "gpu/slice_backend.h"

namespace voxel::gpu {

// Why a CPU column/voxel may legitimately differ from the GL result (counted by tests).
struct NearTies {
  uint64_t coverage = 0;  // column centers exactly on a projected edge (fill-rule decided)
  uint64_t depth = 0;     // crossings within tolerance of a voxel center
};

enum class CpuPrecision {
  kExact,          // double positions, 1/65536-voxel coverage snapping (the fallback backend)
  kGlCompatible,   // float positions, 1/256-voxel snapping: what the GL backend computes
};

class CpuSliceBackend final : public SliceBackend {
 public:
  explicit CpuSliceBackend(unsigned threads = 0, CpuPrecision precision = CpuPrecision::kExact);

  std::string Name() const override {
    return precision_ == CpuPrecision::kExact ? "cpu" : "cpu (gl-compatible)";
  }
  Status Begin(const PreparedMesh& mesh, const Grid& grid, const PassPlan& plan) override;
  void End() override {
    mesh_ = nullptr, plan_ = nullptr;
    early_.reset();
  }
  Status RenderPass(int axis, uint32_t pass, const PassOutput& out, uint32_t* draws,
                    const CancelToken& cancel) override;
  Status RenderSurface(BitVolume* surface, const CancelToken& cancel) override;
  // The crossing sweep (crossing_sweep.h), unless turned off to drive RenderPass per pass.
  bool RendersWholeSolid() const override { return sweep_; }
  // On the sweep with two threads or more, for meshes of EarlyCrossings::kMinTriangles or more
  // (set_early_crossings changes that).
  EarlyCollection* StartEarlyCrossings(const Mesh& mesh, const Grid& grid, bool crop_to_mesh) override;
  bool ExactGeometry() const override { return precision_ == CpuPrecision::kExact; }
  Status RenderSolid(const std::array<bool, 3>& axes, SolidVote vote, const SolidRowSink& rows,
                     bool ordered, uint32_t x_begin, uint32_t x_end, std::array<uint32_t, 3>* draws,
                     std::map<std::string, double>* stage_ms, WindingCounts* winding,
                     const CancelToken& cancel) override;
  // false: the engine drives RenderPass pass by pass (the GL backend's path), for comparison.
  void set_sweep(bool sweep) { sweep_ = sweep; }

  uint64_t KeptBytes() const override;
  void Trim(uint64_t keep_bytes) override;

  // The most the sweep buffers held during the last RenderSolid, and the most kept between jobs
  // by default (a caller's Trim may keep less).
  uint64_t last_sweep_bytes() const { return last_sweep_bytes_; }
  // How the last RenderSolid collected its crossings (SweepTimes::together, together_dropped).
  std::pair<bool, bool> last_sweep_together() const { return last_sweep_together_; }
  // Whether the last RenderSolid took crossings collected while the mesh was prepared.
  bool last_sweep_early() const { return last_sweep_early_; }
  static constexpr uint64_t kKeptSweepBytes = uint64_t(256) << 20;

  // When set, voxels whose value hinges on a near-tie are ORed into *ties per axis render (a
  // depth near-tie marks its voxel, a coverage tie its whole column). For tests.
  void set_tie_sink(BitVolume* ties) { tie_sink_ = ties; }
  // The Y and Z crossings a sweep holds at once (SweepInput::run_crossings). Tests shrink it to
  // sweep small grids in many runs.
  void set_run_crossings(uint64_t crossings) { run_crossings_ = crossings; }
  // Whether the sweep rasterizes the three axes in one pass (SweepInput::together). For tests.
  void set_together(SweepInput::Together together) { together_ = together; }
  // Whether the sweep collects its crossings while the engine prepares the mesh: kAuto as
  // StartEarlyCrossings says, kAlways on any mesh, kNever. For tests.
  enum class Early { kAuto, kAlways, kNever };
  void set_early_crossings(Early early) { early_mode_ = early; }
  // How the sweep resolves a column of several passes (SweepInput::column_rows). For tests.
  void set_column_rows(SweepInput::ColumnRows rows) { column_rows_ = rows; }

 private:
  uint64_t ScratchBytes() const;  // the pass-by-pass scratch volumes
  unsigned threads_;
  CpuPrecision precision_;
  const PreparedMesh* mesh_ = nullptr;
  const PassPlan* plan_ = nullptr;
  Grid grid_;
  std::vector<glm::dvec3> positions_;  // grid units (float-rounded in kGlCompatible)
  BitVolume diff_, diff_entries_;     // per-pass toggles before the prefix XOR
  BitVolume* tie_sink_ = nullptr;
  bool sweep_ = true;
  uint64_t last_sweep_bytes_ = 0;
  std::pair<bool, bool> last_sweep_together_{false, false};
  bool last_sweep_early_ = false;
  uint64_t run_crossings_ = SweepInput().run_crossings;
  SweepInput::Together together_ = SweepInput::Together::kAuto;
  SweepInput::ColumnRows column_rows_ = SweepInput::ColumnRows::kAuto;
  Early early_mode_ = Early::kAuto;
  std::unique_ptr<EarlyCrossings> early_;  // this job's, until End
  std::unique_ptr<SweepWorkspace> sweep_workspace_ = std::make_unique<SweepWorkspace>();
};

}  // namespace voxel::gpu
