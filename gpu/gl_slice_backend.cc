#include "gpu/gl_slice_backend.h"

#include <bit>
#include <chrono>

#include "gpu/cpu_surface.h"
#include "gpu/grid_space.h"
#include "gpu/slicemap_shaders.h"
#include "gpu/voxelizer.h"

namespace voxel::gpu {
namespace {

using Clock = std::chrono::steady_clock;

constexpr uint32_t kNoSentinel = 0xffffffffu;

// Per group and axis: [lo, hi) clip range of its toggles, and the sentinel slice (n, one past
// the grid) that open groups toggle on every crossing to expose odd columns.
struct GroupRange {
  uint32_t lo, hi, sentinel, unused;
};

}  // namespace

StatusOr<std::unique_ptr<GlSliceBackend>> GlSliceBackend::Create(const std::string& egl_device) {
  ASSIGN_OR_RETURN(std::shared_ptr<EglDisplay> display, EglDisplay::Shared(egl_device));
  ASSIGN_OR_RETURN(std::unique_ptr<EglContext> context, EglContext::Create(std::move(display)));
  std::unique_ptr<GlSliceBackend> backend(new GlSliceBackend(std::move(context)));
  RETURN_IF_ERROR(backend->Init());
  return backend;
}

GlSliceBackend::GlSliceBackend(std::unique_ptr<EglContext> context) : context_(std::move(context)) {}
GlSliceBackend::~GlSliceBackend() = default;

Status GlSliceBackend::Init() {
  ASSIGN_OR_RETURN(program_, LinkProgram(kSlicemapVertexShader, kSlicemapFragmentShader));
  uniform_frame_ = glGetUniformLocation(program_.get(), "frame");
  uniform_tile_ = glGetUniformLocation(program_.get(), "tile");
  uniform_axis_ = glGetUniformLocation(program_.get(), "axis");
  uniform_base_ = glGetUniformLocation(program_.get(), "base");
  vao_ = MakeVertexArray();
  positions_ = MakeBuffer();
  groups_ = MakeBuffer();
  indices_ = MakeBuffer();
  ranges_ = MakeBuffer();
  framebuffer_ = MakeFramebuffer();
  glVertexArrayVertexBuffer(vao_.get(), 0, positions_.get(), 0, sizeof(glm::vec3));
  glVertexArrayAttribFormat(vao_.get(), 0, 3, GL_FLOAT, GL_FALSE, 0);
  glVertexArrayAttribBinding(vao_.get(), 0, 0);
  glEnableVertexArrayAttrib(vao_.get(), 0);
  glVertexArrayVertexBuffer(vao_.get(), 1, groups_.get(), 0, sizeof(uint32_t));
  glVertexArrayAttribIFormat(vao_.get(), 1, 1, GL_UNSIGNED_INT, 0);
  glVertexArrayAttribBinding(vao_.get(), 1, 1);
  glEnableVertexArrayAttrib(vao_.get(), 1);
  glVertexArrayElementBuffer(vao_.get(), indices_.get());
  // Parity, not depth: every fragment counts, XORed into the integer attachments.
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  glDisable(GL_BLEND);
  glDisable(GL_MULTISAMPLE);
  glEnable(GL_COLOR_LOGIC_OP);
  glLogicOp(GL_XOR);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  return CheckGlError("GL backend setup");
}

Status GlSliceBackend::EnsureTargets(uint32_t width, uint32_t height) {
  if (width <= target_width_ && height <= target_height_) return Status::Ok();
  target_width_ = std::max(width, target_width_);
  target_height_ = std::max(height, target_height_);
  GLenum buffers[kAttachments];
  for (uint32_t a = 0; a < kAttachments; ++a) {
    targets_[a] = MakeTexture2D();
    glTextureStorage2D(targets_[a].get(), 1, GL_RGBA32UI, GLsizei(target_width_), GLsizei(target_height_));
    glNamedFramebufferTexture(framebuffer_.get(), GL_COLOR_ATTACHMENT0 + a, targets_[a].get(), 0);
    buffers[a] = GL_COLOR_ATTACHMENT0 + a;
  }
  glNamedFramebufferDrawBuffers(framebuffer_.get(), kAttachments, buffers);
  const GLenum complete = glCheckNamedFramebufferStatus(framebuffer_.get(), GL_DRAW_FRAMEBUFFER);
  if (complete != GL_FRAMEBUFFER_COMPLETE) {
    target_width_ = target_height_ = 0;
    return Unavailable("GL: slicemap framebuffer incomplete (status 0x" + std::to_string(complete) + ")");
  }
  return CheckGlError("allocating slicemap targets");
}

Status GlSliceBackend::Begin(const PreparedMesh& mesh, const Grid& grid, const PassPlan& plan) {
  mesh_ = &mesh;
  plan_ = &plan;
  grid_ = grid;
  snapped_ = SnappedGridPositions(mesh, grid);

  // A vertex belongs to exactly one group (groups are unions of connected components).
  std::vector<uint32_t> vertex_group(snapped_.size(), 0);
  for (uint32_t g = 0; g < mesh.groups.size(); ++g)
    for (uint32_t t = 0; t < mesh.groups[g].triangle_count; ++t)
      for (int c = 0; c < 3; ++c) vertex_group[mesh.triangles[mesh.groups[g].first_triangle + t][c]] = g;

  std::vector<GroupRange> ranges(mesh.groups.size() * 3);
  for (uint32_t g = 0; g < mesh.groups.size(); ++g)
    for (int axis = 0; axis < 3; ++axis) {
      const uint32_t n = grid.dims[axis];
      ranges[g * 3 + axis] = mesh.groups[g].closed
                                 ? GroupRange{plan.boxes[g].lo[axis], plan.boxes[g].hi[axis], kNoSentinel, 0}
                                 : GroupRange{0, n, n, 0};
    }

  // Triangles reordered pass by pass so that each pass is one contiguous draw.
  std::vector<uint32_t> indices;
  indices.reserve(mesh.triangles.size() * 3);
  pass_indices_.clear();
  for (const Pass& pass : plan.passes) {
    const uint32_t first = uint32_t(indices.size());
    for (uint32_t g : pass.groups)
      for (uint32_t t = 0; t < mesh.groups[g].triangle_count; ++t) {
        const glm::uvec3 tri = mesh.triangles[mesh.groups[g].first_triangle + t];
        indices.insert(indices.end(), {tri.x, tri.y, tri.z});
      }
    pass_indices_.emplace_back(first, uint32_t(indices.size()) - first);
  }
  auto upload = [](const GlBuffer& buffer, size_t bytes, const void* data) {
    glNamedBufferData(buffer.get(), GLsizeiptr(std::max<size_t>(bytes, 16)), bytes ? data : nullptr,
                      GL_STATIC_DRAW);
  };
  upload(positions_, snapped_.size() * sizeof(glm::vec3), snapped_.data());
  upload(groups_, vertex_group.size() * sizeof(uint32_t), vertex_group.data());
  upload(indices_, indices.size() * sizeof(uint32_t), indices.data());
  upload(ranges_, ranges.size() * sizeof(GroupRange), ranges.data());
  readback_ms_ = 0.0;
  return CheckGlError("uploading the mesh");
}

Status GlSliceBackend::RenderPass(int axis, uint32_t pass_index, BitVolume* parity,
                                  BitVolume* odd_columns, uint32_t* draws,
                                  const CancelToken& cancel) {
  const Pass& pass = plan_->passes[pass_index];
  const auto frame = AxisFrame(axis);
  const uint32_t nu = grid_.dims[frame[0]], nv = grid_.dims[frame[1]], n = grid_.dims[frame[2]];
  const uint32_t slices = n + (pass.open ? 1 : 0);
  const uint32_t tile_w = std::min(nu, kMaxTileSize), tile_h = std::min(nv, kMaxTileSize);
  RETURN_IF_ERROR(EnsureTargets(tile_w, tile_h));
  const auto [first_index, index_count] = pass_indices_[pass_index];
  if (index_count == 0) return Status::Ok();

  glUseProgram(program_.get());
  glBindVertexArray(vao_.get());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, ranges_.get());
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_.get());
  glUniform3i(uniform_frame_, frame[0], frame[1], frame[2]);
  glUniform1i(uniform_axis_, axis);
  for (uint32_t v0 = 0; v0 < nv; v0 += kMaxTileSize)
    for (uint32_t u0 = 0; u0 < nu; u0 += kMaxTileSize) {
      const uint32_t w = std::min(kMaxTileSize, nu - u0), h = std::min(kMaxTileSize, nv - v0);
      glViewport(0, 0, GLsizei(w), GLsizei(h));
      glUniform4f(uniform_tile_, float(u0), float(v0), float(w), float(h));
      for (uint32_t base = 0; base < slices; base += kBitsPerRange) {
        RETURN_IF_ERROR(cancel.Check());
        const uint32_t attachments = std::min(kAttachments, (slices - base + 127) / 128);
        const GLuint zero[4] = {0, 0, 0, 0};
        for (uint32_t a = 0; a < attachments; ++a) glClearBufferuiv(GL_COLOR, GLint(a), zero);
        glUniform1i(uniform_base_, GLint(base));
        glDrawElements(GL_TRIANGLES, GLsizei(index_count), GL_UNSIGNED_INT,
                       reinterpret_cast<const void*>(uintptr_t(first_index) * sizeof(uint32_t)));
        if (draws) ++*draws;
        const Clock::time_point read_start = Clock::now();
        staging_.resize(size_t(w) * h * 4 * attachments);
        for (uint32_t a = 0; a < attachments; ++a) {
          glReadBuffer(GL_COLOR_ATTACHMENT0 + a);
          glReadPixels(0, 0, GLsizei(w), GLsizei(h), GL_RGBA_INTEGER, GL_UNSIGNED_INT,
                       staging_.data() + size_t(a) * w * h * 4);
        }
        RETURN_IF_ERROR(CheckGlError("slicemap draw and readback"));
        ScatterRange(axis, u0, v0, w, h, base, attachments, parity, pass.open ? odd_columns : nullptr);
        readback_ms_ += std::chrono::duration<double, std::milli>(Clock::now() - read_start).count();
      }
    }
  return Status::Ok();
}

void GlSliceBackend::ScatterRange(int axis, uint32_t u0, uint32_t v0, uint32_t width,
                                  uint32_t height, uint32_t base, uint32_t attachments,
                                  BitVolume* parity, BitVolume* odd) {
  const uint32_t n = grid_.dims[axis];
  const size_t plane = size_t(width) * height * 4;
  for (uint32_t pv = 0; pv < height; ++pv)
    for (uint32_t pu = 0; pu < width; ++pu) {
      const uint32_t i = u0 + pu, j = v0 + pv;
      const uint32_t* texel = staging_.data() + (size_t(pv) * width + pu) * 4;
      for (uint32_t q = 0; q < attachments * 4; ++q) {
        uint32_t word = texel[(q >> 2) * plane + (q & 3)];
        if (!word) continue;
        const uint32_t k0 = base + q * 32;
        if (k0 + 32 > n) {  // the word holds the sentinel slice or lies past the grid
          if (odd && n >= k0 && n < k0 + 32 && ((word >> (n - k0)) & 1u)) {
            const uint32_t row = axis == 2 ? i : j, bit = axis == 2 ? j : i;  // MakeColumnMask layout
            odd->Row(row, 0)[bit >> 6] |= uint64_t(1) << (bit & 63);
          }
          word &= n > k0 ? (n - k0 >= 32 ? 0xffffffffu : (1u << (n - k0)) - 1u) : 0u;
          if (!word) continue;
        }
        if (axis == 1) {  // u = z, v = x: slices run along the row's own y bits
          parity->Row(j, i)[k0 >> 6] |= uint64_t(word) << (k0 & 63);
          continue;
        }
        while (word) {
          const uint32_t k = k0 + uint32_t(std::countr_zero(word));
          word &= word - 1;
          if (axis == 2) parity->Row(i, k)[j >> 6] |= uint64_t(1) << (j & 63);  // (x,y) = (i,j)
          else parity->Row(k, j)[i >> 6] |= uint64_t(1) << (i & 63);            // (y,z) = (i,j)
        }
      }
    }
}

Status GlSliceBackend::RenderSurface(BitVolume* surface, const CancelToken& cancel) {
  RETURN_IF_ERROR(cancel.Check());
  SurfaceVoxelsCpu(snapped_, mesh_->triangles, 0, surface, nullptr);
  return Status::Ok();
}

double GlSliceBackend::TakeReadbackMs() {
  const double ms = readback_ms_;
  readback_ms_ = 0.0;
  return ms;
}

}  // namespace voxel::gpu
