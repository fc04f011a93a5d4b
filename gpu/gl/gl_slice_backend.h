// The GL backend: XOR slicemaps on a headless EGL context (docs/engine.md section 3; the method is the paper "Adaptable Voxelization").
//
// Per pass and axis: orthographic draw of the pass's triangles onto a tile of up to
// kMaxTileSize^2 columns with up to 8 RGBA32UI attachments (1024 slices per bit range), then
// readback into the volume. Framebuffer textures are kept across jobs (allocation is slow).
// Owns its context: create, use and destroy it on one thread.
#pragma once

#include <memory>
#include <string>
#include <vector>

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
  double TakeReadbackMs() override;
  // The slicemap targets, the surface bit buffer and the readback staging (host memory on
  // llvmpipe, device memory on a GPU but for the staging).
  uint64_t KeptBytes() const override;
  void Trim(uint64_t keep_bytes) override;

 private:
  explicit GlSliceBackend(std::unique_ptr<EglContext> context);
  Status Init();
  Status EnsureTargets(uint32_t width, uint32_t height);
  // Draws pass `pass_index` along `axis` with the given face culling (GL_NONE: none) into
  // parity/odd, every tile and bit range.
  Status DrawPass(int axis, uint32_t pass_index, GLenum cull, BitVolume* parity, BitVolume* odd,
                  uint32_t* draws, const CancelToken& cancel);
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
  std::vector<uint32_t> staging_;
  double readback_ms_ = 0.0;
};

}  // namespace voxel::gpu
