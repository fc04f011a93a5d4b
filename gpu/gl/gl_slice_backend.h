// The GL backend: XOR slicemaps on a headless EGL context (docs/engine.md section 3; the method is the paper "Adaptable Voxelization").
//
// Per pass and axis: orthographic draw of the pass's triangles onto a tile of up to
// kMaxTileSize^2 columns with up to 8 RGBA32UI attachments (1024 slices per bit range). By
// default the backend makes the whole solid (RenderSolid, gl_device_vote.cc): compute passes
// accumulate each drawn range into per-axis device buffers and vote there
// (gpu/gl/vote_shaders.h), and only the voted bits are read back, once per chunk of x slabs.
// With set_device_vote(false) the engine drives RenderPass instead: every range is read back
// into the caller's volumes and voted on the host (the old path, kept for comparison).
// Framebuffer textures and device buffers are kept across jobs (allocation is slow). Owns its
// context: create, use and destroy it on one thread.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <glm/vec2.hpp>

#include "gpu/gl/egl_context.h"
#include "gpu/gl/gl_objects.h"
#include "gpu/slice_backend.h"

namespace voxel::gpu {

class GlSliceBackend final : public SliceBackend {
 public:
  static constexpr uint32_t kMaxTileSize = 2048;
  static constexpr uint32_t kAttachments = 8;
  static constexpr uint32_t kBitsPerRange = kAttachments * 128;

  // Opens (or shares) the EGL display for `egl_device` and makes a context current here.
  static StatusOr<std::unique_ptr<GlSliceBackend>> Create(const std::string& egl_device);
  ~GlSliceBackend() override;

  // "gl: <GL_RENDERER> [egl device <index>]".
  std::string Name() const override {
    return "gl: " + context_->renderer() + " [egl device " +
           std::to_string(context_->display().device().index) + "]";
  }
  Status Begin(const PreparedMesh& mesh, const Grid& grid, const PassPlan& plan) override;
  void End() override { mesh_ = nullptr, plan_ = nullptr; }
  Status RenderPass(int axis, uint32_t pass, const PassOutput& out, uint32_t* draws,
                    const CancelToken& cancel) override;
  Status RenderSurface(BitVolume* surface, const CancelToken& cancel) override;
  // The vote on the device, with the voxels of RenderPass plus gpu/vote.h (the winding vote's
  // refinement runs on the host, on the read-back solid and leak masks). The whole solid is
  // made for the winding vote; otherwise only the chunks of x slabs that meet [x_begin, x_end).
  bool RendersWholeSolid() const override { return device_vote_; }
  Status RenderSolid(const std::array<bool, 3>& axes, SolidVote vote, const SolidRowSink& rows,
                     bool ordered, uint32_t x_begin, uint32_t x_end, std::array<uint32_t, 3>* draws,
                     std::map<std::string, double>* stage_ms, WindingCounts* winding,
                     const CancelToken& cancel) override;
  // false: RendersWholeSolid() is false, so the engine reads back every pass (for comparison).
  void set_device_vote(bool device_vote) { device_vote_ = device_vote; }
  double TakeReadbackMs() override;
  uint64_t TakeReadbackBytes() override;
  // The slicemap targets, the vote's device buffers, the surface bit buffer and the readback
  // staging (host memory on llvmpipe, device memory on a GPU but for the staging).
  uint64_t KeptBytes() const override;
  void Trim(uint64_t keep_bytes) override;
  // The device buffers of one vote chunk stay within this, when one x slab allows it (and each
  // within GL_MAX_SHADER_STORAGE_BLOCK_SIZE always).
  static constexpr uint64_t kVoteChunkBytes = uint64_t(384) << 20;
  // Another bound than kVoteChunkBytes (tests make many small chunks with it).
  void set_vote_chunk_bytes(uint64_t bytes) { vote_chunk_bytes_ = bytes; }

 private:
  explicit GlSliceBackend(std::unique_ptr<EglContext> context);
  Status Init();
  Status EnsureTargets(uint32_t width, uint32_t height);
  // Draws pass `pass_index` along `axis` with the given face culling (GL_NONE: none) into
  // parity/odd, every tile and bit range.
  Status DrawPass(int axis, uint32_t pass_index, GLenum cull, BitVolume* parity, BitVolume* odd,
                  uint32_t* draws, const CancelToken& cancel);
  // Face culling and the draw state every range needs (a compute dispatch changes bindings).
  void SetDrawState(GLenum cull);
  // One bit range [base, base + 128 * attachments) of pass `pass_index` along `axis` on the tile
  // of columns (u0, v0) + [0, w) x [0, h), into the targets; only the texels in `scissor` (x, y,
  // w, h) when set. The tile, not the scissor, decides the transform and so the clipping, which
  // rounds: a tile must be placed as DrawPass places it for the same voxels.
  void DrawRange(int axis, uint32_t pass_index, uint32_t u0, uint32_t v0, uint32_t w, uint32_t h,
                 uint32_t base, uint32_t attachments, const GLint* scissor = nullptr);
  struct VoteChunk;
  // Draws pass `pass_index` along `axis` for `chunk` and copies it into `dst` (column layout;
  // stored when `store`, else ORed) and, when `totals` is set, its crossing parity into it.
  Status DrawPassToDevice(int axis, uint32_t pass_index, GLenum cull, const VoteChunk& chunk,
                          GLuint dst, bool store, GLuint totals, uint32_t* draws,
                          const CancelToken& cancel);
  // The columns [lo, hi) of the chunk along `axis` that pass `pass_index` can draw (empty when
  // lo >= hi in u or v).
  void PassColumns(int axis, uint32_t pass_index, const VoteChunk& chunk, glm::uvec2* lo,
                   glm::uvec2* hi) const;
  Status RenderChunk(const std::array<bool, 3>& axes, bool leak_aware, const VoteChunk& chunk,
                     int mode, std::array<uint32_t, 3>* draws, double* vote_ms,
                     const CancelToken& cancel);
  void ScatterRange(int axis, uint32_t u0, uint32_t v0, uint32_t width, uint32_t height,
                    uint32_t base, uint32_t attachments, BitVolume* parity, BitVolume* odd,
                    uint32_t odd_slice);

  std::unique_ptr<EglContext> context_;  // declared first: destroyed last
  GlProgram programs_[kAttachments];  // by attachment count - 1
  GlProgram surface_program_;
  GlBuffer surface_bits_;
  size_t surface_bits_bytes_ = 0;
  GlVertexArray vao_;
  GlBuffer positions_, groups_, indices_, ranges_, planes_;
  GlFramebuffer framebuffer_;
  GlTexture targets_[kAttachments];
  uint32_t target_width_ = 0, target_height_ = 0;

  // Per job.
  const PreparedMesh* mesh_ = nullptr;
  const PassPlan* plan_ = nullptr;
  Grid grid_;
  std::vector<glm::vec3> positions_grid_;  // grid units, as uploaded
  std::vector<std::pair<uint32_t, uint32_t>> pass_indices_;  // first index, count per pass
  std::vector<uint32_t> odd_slice_;  // per group * 3 + axis: slice holding the crossing parity
  // Per pass * 3 + axis: the columns [lo, hi) along u, v that its draw can cover (from the
  // vertices, with a margin for snapping) and the slices [lo, hi) its parity can toggle (a
  // closed pass's clip ranges; an open pass's whole axis and crossing parity slice). The device
  // vote draws, copies and accumulates only there: outside, a pass's bits are zero.
  struct PassBox {
    glm::uvec2 lo, hi;
    uint32_t slice_lo, slice_hi;
  };
  std::vector<PassBox> pass_boxes_;
  std::vector<uint32_t> staging_;
  double readback_ms_ = 0.0;
  uint64_t readback_bytes_ = 0;

  // The device vote.
  struct DeviceBuffer {
    GlBuffer buffer;
    size_t bytes = 0;
  };
  // Makes `b` hold at least `bytes` (contents undefined).
  static void EnsureBuffer(DeviceBuffer* b, size_t bytes);
  // fn(buffer) for each buffer the device vote keeps between jobs (empty_ aside: Init makes it
  // once), for KeptBytes and Trim; `self` is *this, const or not.
  template <typename Self, typename Fn>
  static void ForEachVoteBuffer(Self& self, Fn&& fn) {
    for (auto* b : {&self.exits_, &self.entries_, &self.exit_totals_, &self.entry_totals_,
                    &self.vote_out_})
      fn(*b);
    for (int a = 0; a < 3; ++a)
      for (auto* b : {&self.solid_[a], &self.full_[a], &self.half_[a], &self.leak_[a]}) fn(*b);
  }
  bool device_vote_ = true;
  uint64_t vote_chunk_bytes_ = kVoteChunkBytes;
  GlProgram copy_programs_[kAttachments];  // by attachment count - 1
  GlProgram accumulate_program_, transpose_program_, vote_program_;
  DeviceBuffer solid_[3], full_[3], half_[3], leak_[3];  // per axis
  DeviceBuffer exits_, entries_, exit_totals_, entry_totals_, vote_out_, empty_;
  std::vector<uint64_t> vote_staging_;
  uint64_t max_ssbo_bytes_ = 0;
};

}  // namespace voxel::gpu
