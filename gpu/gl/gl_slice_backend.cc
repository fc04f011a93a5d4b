#include "gpu/gl/gl_slice_backend.h"

#include <algorithm>
#include <bit>
#include <glm/common.hpp>
#include <glm/vec2.hpp>
#include <glm/vec4.hpp>
#include <cmath>
#include <chrono>

#include "gpu/gl/bit_transpose.h"
#include "gpu/grid_space.h"
#include "gpu/gl/slicemap_shaders.h"
#include "gpu/gl/surface_shader.h"
#include "gpu/gl/vote_shaders.h"
#include "gpu/voxelizer.h"

namespace voxel::gpu {
namespace {

using Clock = std::chrono::steady_clock;

constexpr uint32_t kNoSentinel = 0xffffffffu;

// Per group and axis: [lo, hi) clip range of its toggles, and the extra slice that an open
// group toggles on every crossing so that its final bit is the column's crossing parity (odd =
// leak). When every vertex lies before the last voxel center, every crossing already toggles
// slice n - 1, which then doubles as that flag and no extra slice (or bit range) is needed;
// otherwise the extra slice is n, one past the grid.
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
  // The exactness argument (grid_space.h) needs the rasterizer's subpixel grid to contain our
  // 1/256 snapping grid, and a full bit range needs eight colour attachments.
  GLint subpixel_bits = 0, attachments = 0;
  glGetIntegerv(GL_SUBPIXEL_BITS, &subpixel_bits);
  glGetIntegerv(GL_MAX_COLOR_ATTACHMENTS, &attachments);
  if (subpixel_bits < kGlSubpixelBits || attachments < GLint(kAttachments))
    return Unavailable("GL: " + context_->renderer() + " has " + std::to_string(subpixel_bits) +
                       " subpixel bits and " + std::to_string(attachments) +
                       " colour attachments; the slicemap needs 8 and 8");
  for (uint32_t a = 0; a < kAttachments; ++a) {
    const std::string count = "#version 450 core\n#define ATTACHMENTS " + std::to_string(a + 1) + "\n";
    ASSIGN_OR_RETURN(programs_[a], LinkProgram(kSlicemapVertexShader, count + kSlicemapFragmentShader));
    ASSIGN_OR_RETURN(copy_programs_[a], LinkComputeProgram(count + kCopySlicemapShader));
  }
  ASSIGN_OR_RETURN(surface_program_, LinkComputeProgram(kSurfaceComputeShader));

  ASSIGN_OR_RETURN(accumulate_program_, LinkComputeProgram(kAccumulateOpenShader));
  ASSIGN_OR_RETURN(transpose_program_, LinkComputeProgram("#version 450 core\n#define SWAPS " +
                                                         TransposeSwaps() + "\n" + kTransposeShader));
  ASSIGN_OR_RETURN(vote_program_, LinkComputeProgram(kVoteShader));
  const GLint units[kAttachments] = {0, 1, 2, 3, 4, 5, 6, 7};
  for (const GlProgram& copy : copy_programs_)
    glProgramUniform1iv(copy.get(), glGetUniformLocation(copy.get(), "slices"), GLsizei(kAttachments), units);
  GLint64 max_block = 0;
  glGetInteger64v(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &max_block);
  max_ssbo_bytes_ = uint64_t(std::max<GLint64>(max_block, 1 << 24));
  EnsureBuffer(&empty_, 16);
  surface_bits_ = MakeBuffer();
  vao_ = MakeVertexArray();
  positions_ = MakeBuffer();
  groups_ = MakeBuffer();
  indices_ = MakeBuffer();
  ranges_ = MakeBuffer();
  planes_ = MakeBuffer();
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
    // Integer textures are incomplete (read as zero) with linear filters; the vote fetches them.
    glTextureParameteri(targets_[a].get(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(targets_[a].get(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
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
  positions_grid_ = GridPositions(mesh, grid);

  // A vertex belongs to exactly one group (groups are unions of connected components).
  std::vector<uint32_t> vertex_group(positions_grid_.size(), 0);
  for (uint32_t g = 0; g < mesh.groups.size(); ++g)
    for (uint32_t t = 0; t < mesh.groups[g].triangle_count; ++t)
      for (int c = 0; c < 3; ++c) vertex_group[mesh.triangles[mesh.groups[g].first_triangle + t][c]] = g;

  std::vector<GroupRange> ranges(mesh.groups.size() * 3);
  for (uint32_t g = 0; g < mesh.groups.size(); ++g)
    for (int axis = 0; axis < 3; ++axis) {
      const uint32_t n = grid.dims[axis];
      if (mesh.groups[g].closed) {
        ranges[g * 3 + axis] = GroupRange{plan.boxes[g].lo[axis], plan.boxes[g].hi[axis], kNoSentinel, 0};
        continue;
      }
      float max_depth = -INFINITY;
      for (uint32_t t = 0; t < mesh.groups[g].triangle_count; ++t)
        for (int c = 0; c < 3; ++c)
          max_depth = std::max(max_depth, positions_grid_[mesh.triangles[mesh.groups[g].first_triangle + t][c]][axis]);
      // The margin covers GL's float interpolation of the depth.
      const bool last_voxel_sees_all = double(max_depth) < double(n) - 0.5 - 1e-3;
      ranges[g * 3 + axis] = GroupRange{0, n, last_voxel_sees_all ? kNoSentinel : n, 0};
    }
  odd_slice_.assign(mesh.groups.size() * 3, 0);
  for (size_t i = 0; i < ranges.size(); ++i)
    odd_slice_[i] = ranges[i].sentinel == kNoSentinel ? ranges[i].hi - 1 : ranges[i].sentinel;

  // Triangles reordered pass by pass so that each pass is one contiguous draw, with their
  // unsnapped planes in the same order (the fragment shader's exact depths).
  std::vector<uint32_t> indices;
  indices.reserve(mesh.triangles.size() * 3);
  std::vector<glm::vec4> planes;
  planes.reserve(mesh.triangles.size() * 4);
  auto add_planes = [&](const glm::uvec3& tri) {
    const glm::vec3 p[3] = {positions_grid_[tri.x], positions_grid_[tri.y], positions_grid_[tri.z]};
    planes.emplace_back(p[0], 0.0f);
    for (int axis = 0; axis < 3; ++axis) {
      const auto f = AxisFrame(axis);
      const glm::dvec3 q0(p[0][f[0]], p[0][f[1]], p[0][f[2]]);
      const glm::dvec3 e1 = glm::dvec3(p[1][f[0]], p[1][f[1]], p[1][f[2]]) - q0;
      const glm::dvec3 e2 = glm::dvec3(p[2][f[0]], p[2][f[1]], p[2][f[2]]) - q0;
      const double nu = e1.y * e2.z - e1.z * e2.y, nv = e1.z * e2.x - e1.x * e2.z;
      const double nw = e1.x * e2.y - e1.y * e2.x;
      const float w_min = std::min({p[0][f[2]], p[1][f[2]], p[2][f[2]]});
      const float w_max = std::max({p[0][f[2]], p[1][f[2]], p[2][f[2]]});
      planes.push_back(nw != 0.0 ? glm::vec4(float(-nu / nw), float(-nv / nw), w_min, w_max)
                                 : glm::vec4(0.0f, 0.0f, 1.0f, 0.0f));
    }
  };
  pass_indices_.clear();
  for (const Pass& pass : plan.passes) {
    const uint32_t first = uint32_t(indices.size());
    for (uint32_t g : pass.groups)
      for (uint32_t t = 0; t < mesh.groups[g].triangle_count; ++t) {
        const glm::uvec3 tri = mesh.triangles[mesh.groups[g].first_triangle + t];
        indices.insert(indices.end(), {tri.x, tri.y, tri.z});
        add_planes(tri);
      }
    pass_indices_.emplace_back(first, uint32_t(indices.size()) - first);
  }
  pass_boxes_.assign(plan.passes.size() * 3, PassBox{{0, 0}, {0, 0}, 0, 0});
  for (uint32_t p = 0; p < plan.passes.size(); ++p)
    for (int axis = 0; axis < 3; ++axis) {
      const auto f = AxisFrame(axis);
      glm::vec2 lo(INFINITY), hi(-INFINITY);
      uint32_t slice_lo = grid.dims[axis], slice_hi = 0;
      for (uint32_t g : plan.passes[p].groups) {
        const GroupRange& r = ranges[g * 3 + axis];
        slice_lo = std::min(slice_lo, r.lo);
        slice_hi = std::max({slice_hi, r.hi, r.sentinel == kNoSentinel ? 0u : r.sentinel + 1});
        for (uint32_t t = 0; t < mesh.groups[g].triangle_count; ++t)
          for (int c = 0; c < 3; ++c) {
            const glm::vec3& q = positions_grid_[mesh.triangles[mesh.groups[g].first_triangle + t][c]];
            lo = glm::min(lo, glm::vec2(q[f[0]], q[f[1]]));
            hi = glm::max(hi, glm::vec2(q[f[0]], q[f[1]]));
          }
      }
      PassBox& box = pass_boxes_[p * 3 + axis];
      if (slice_lo >= slice_hi || !(lo.x <= hi.x && lo.y <= hi.y)) continue;  // draws nothing
      // Column i is covered only where i + 0.5 lies within the snapped (by <= 1/512) vertices.
      for (int k = 0; k < 2; ++k) {
        const double n = grid.dims[f[k]];
        box.lo[k] = uint32_t(std::clamp(std::floor(double(lo[k])) - 1.0, 0.0, n));
        box.hi[k] = uint32_t(std::clamp(std::ceil(double(hi[k])) + 1.0, 0.0, n));
      }
      box.slice_lo = slice_lo, box.slice_hi = slice_hi;
    }
  auto upload = [](const GlBuffer& buffer, size_t bytes, const void* data) {
    glNamedBufferData(buffer.get(), GLsizeiptr(std::max<size_t>(bytes, 16)), bytes ? data : nullptr,
                      GL_STATIC_DRAW);
  };
  upload(positions_, positions_grid_.size() * sizeof(glm::vec3), positions_grid_.data());
  upload(groups_, vertex_group.size() * sizeof(uint32_t), vertex_group.data());
  upload(indices_, indices.size() * sizeof(uint32_t), indices.data());
  upload(ranges_, ranges.size() * sizeof(GroupRange), ranges.data());
  upload(planes_, planes.size() * sizeof(glm::vec4), planes.data());
  readback_ms_ = 0.0;
  readback_bytes_ = 0;
  return CheckGlError("uploading the mesh");
}

Status GlSliceBackend::RenderPass(int axis, uint32_t pass_index, const PassOutput& out,
                                  uint32_t* draws, const CancelToken& cancel) {
  if (mesh_ == nullptr) return FailedPrecondition("gl backend: no job; call Begin first");
  if (!out.entries) return DrawPass(axis, pass_index, GL_NONE, out.parity, out.odd, draws, cancel);
  // Split by facing as two culled draws rather than one draw into twice the attachments:
  // fill (one logic op per attachment per fragment) dominates, and each fragment then writes
  // only its own half. Window space is (u, v) with y up, so GL's counter-clockwise front faces
  // are normals along +w, as on the CPU.
  RETURN_IF_ERROR(DrawPass(axis, pass_index, GL_BACK, out.parity, out.odd, draws, cancel));
  return DrawPass(axis, pass_index, GL_FRONT, out.entries, out.odd_entries, draws, cancel);
}

Status GlSliceBackend::DrawPass(int axis, uint32_t pass_index, GLenum cull, BitVolume* parity,
                                BitVolume* odd, uint32_t* draws, const CancelToken& cancel) {
  const Pass& pass = plan_->passes[pass_index];
  const auto frame = AxisFrame(axis);
  const uint32_t nu = grid_.dims[frame[0]], nv = grid_.dims[frame[1]], n = grid_.dims[frame[2]];
  // An open pass is one group; its crossing parity is in slice odd_slice (n or n - 1).
  const uint32_t odd_slice = pass.open ? odd_slice_[pass.groups[0] * 3 + axis] : 0;
  const uint32_t slices = pass.open ? std::max(n, odd_slice + 1) : n;
  const uint32_t tile_w = std::min(nu, kMaxTileSize), tile_h = std::min(nv, kMaxTileSize);
  RETURN_IF_ERROR(EnsureTargets(tile_w, tile_h));
  const auto [first_index, index_count] = pass_indices_[pass_index];
  if (index_count == 0) return Status::Ok();

  SetDrawState(cull);
  for (uint32_t v0 = 0; v0 < nv; v0 += kMaxTileSize)
    for (uint32_t u0 = 0; u0 < nu; u0 += kMaxTileSize) {
      const uint32_t w = std::min(kMaxTileSize, nu - u0), h = std::min(kMaxTileSize, nv - v0);
      for (uint32_t base = 0; base < slices; base += kBitsPerRange) {
        RETURN_IF_ERROR(cancel.Check());
        const uint32_t attachments = std::min(kAttachments, (slices - base + 127) / 128);
        DrawRange(axis, pass_index, u0, v0, w, h, base, attachments);
        if (draws) ++*draws;
        // Drawing is asynchronous: finish it here so that "readback" times only the transfer.
        glFinish();
        const Clock::time_point read_start = Clock::now();
        staging_.resize(size_t(w) * h * 4 * attachments);
        for (uint32_t a = 0; a < attachments; ++a) {
          glReadBuffer(GL_COLOR_ATTACHMENT0 + a);
          glReadPixels(0, 0, GLsizei(w), GLsizei(h), GL_RGBA_INTEGER, GL_UNSIGNED_INT,
                       staging_.data() + size_t(a) * w * h * 4);
        }
        readback_bytes_ += uint64_t(w) * h * 16 * attachments;
        RETURN_IF_ERROR(CheckGlError("slicemap draw and readback"));
        ScatterRange(axis, u0, v0, w, h, base, attachments, parity, pass.open ? odd : nullptr,
                     odd_slice);
        readback_ms_ += std::chrono::duration<double, std::milli>(Clock::now() - read_start).count();
      }
    }
  return Status::Ok();
}

void GlSliceBackend::SetDrawState(GLenum cull) {
  if (cull == GL_NONE) {
    glDisable(GL_CULL_FACE);
  } else {
    glEnable(GL_CULL_FACE);
    glCullFace(cull);
  }
}

void GlSliceBackend::DrawRange(int axis, uint32_t pass_index, uint32_t u0, uint32_t v0, uint32_t w,
                               uint32_t h, uint32_t base, uint32_t attachments,
                               const GLint* scissor) {
  const auto frame = AxisFrame(axis);
  const auto [first_index, index_count] = pass_indices_[pass_index];
  glBindVertexArray(vao_.get());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, ranges_.get());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, planes_.get());
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_.get());
  glViewport(0, 0, GLsizei(w), GLsizei(h));
  if (scissor) {
    glEnable(GL_SCISSOR_TEST);
    glScissor(scissor[0], scissor[1], scissor[2], scissor[3]);
  } else {
    glDisable(GL_SCISSOR_TEST);
  }
  const GLuint program = programs_[attachments - 1].get();
  glUseProgram(program);
  glUniform3i(glGetUniformLocation(program, "frame"), frame[0], frame[1], frame[2]);
  glUniform4f(glGetUniformLocation(program, "tile"), float(u0), float(v0), float(w), float(h));
  glUniform1i(glGetUniformLocation(program, "axis"), axis);
  glUniform1i(glGetUniformLocation(program, "base"), GLint(base));
  glUniform1ui(glGetUniformLocation(program, "first_triangle"), GLuint(first_index / 3));
  // Only the attachments this range uses are drawn to (logic op work is per attachment).
  static constexpr GLenum kBuffers[kAttachments] = {
      GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2, GL_COLOR_ATTACHMENT3,
      GL_COLOR_ATTACHMENT4, GL_COLOR_ATTACHMENT5, GL_COLOR_ATTACHMENT6, GL_COLOR_ATTACHMENT7};
  glNamedFramebufferDrawBuffers(framebuffer_.get(), GLsizei(attachments), kBuffers);
  const GLuint zero[4] = {0, 0, 0, 0};
  for (uint32_t a = 0; a < attachments; ++a) glClearBufferuiv(GL_COLOR, GLint(a), zero);
  glDrawElements(GL_TRIANGLES, GLsizei(index_count), GL_UNSIGNED_INT,
                 reinterpret_cast<const void*>(uintptr_t(first_index) * sizeof(uint32_t)));
}

void GlSliceBackend::ScatterRange(int axis, uint32_t u0, uint32_t v0, uint32_t width,
                                  uint32_t height, uint32_t base, uint32_t attachments,
                                  BitVolume* parity, BitVolume* odd, uint32_t odd_slice) {
  const uint32_t n = grid_.dims[axis];
  const size_t plane = size_t(width) * height * 4;
  const uint32_t words = attachments * 4;
  auto texel_word = [&](uint32_t pu, uint32_t pv, uint32_t q) {
    return staging_[(q >> 2) * plane + (size_t(pv) * width + pu) * 4 + (q & 3)];
  };
  // Odd columns of open passes: slice odd_slice. MakeColumnMask layout is
  // X: row z, bits y; Y: row x, bits z; Z: row x, bits y.
  const bool has_sentinel = odd && odd_slice >= base && odd_slice < base + words * 32;
  const uint32_t sentinel_q = has_sentinel ? (odd_slice - base) / 32 : 0;
  const uint32_t sentinel_bit = has_sentinel ? (odd_slice - base) % 32 : 0;

  if (axis == 1) {  // u = z, v = x: the slices are the row's own y bits, copied a word at a time
    for (uint32_t pv = 0; pv < height; ++pv)
      for (uint32_t pu = 0; pu < width; ++pu) {
        const uint32_t z = u0 + pu, x = v0 + pv;
        uint64_t* row = parity->Row(x, z);
        for (uint32_t q = 0; q < words; ++q) {
          uint32_t word = texel_word(pu, pv, q);
          if (!word) continue;
          const uint32_t k0 = base + q * 32;
          if (has_sentinel && q == sentinel_q && ((word >> sentinel_bit) & 1u))
            odd->Row(x, 0)[z >> 6] |= uint64_t(1) << (z & 63);
          if (k0 >= n) continue;
          if (n - k0 < 32) word &= (1u << (n - k0)) - 1u;
          row[k0 >> 6] |= uint64_t(word) << (k0 & 63);
        }
      }
    return;
  }

  // X and Z: texels hold bits along x (resp. z) but rows hold bits along y, so 64 texels that
  // are consecutive in y are gathered and transposed as one 64x64 bit block. For Z, y is the
  // tile's v; for X, y is the tile's u. Tiles start at multiples of 64, so blocks are aligned.
  const bool y_is_v = axis == 2;
  const uint32_t outer = y_is_v ? width : height;  // x for Z, z for X
  const uint32_t along = y_is_v ? height : width;  // y within the tile
  const uint32_t y0 = y_is_v ? v0 : u0;
  uint64_t block[64];
  for (uint32_t o = 0; o < outer; ++o)
    for (uint32_t b = 0; b < along; b += 64) {
      const uint32_t count = std::min<uint32_t>(64, along - b);
      for (uint32_t q = 0; q < words; ++q) {
        uint64_t any = 0;
        for (uint32_t r = 0; r < count; ++r) {
          block[r] = y_is_v ? texel_word(o, b + r, q) : texel_word(b + r, o, q);
          any |= block[r];
        }
        if (!any) continue;
        for (uint32_t r = count; r < 64; ++r) block[r] = 0;
        Transpose64(block);  // block[s] = bits over y of slice base + q * 32 + s
        const uint32_t word_index = (y0 + b) >> 6;
        const uint32_t fixed = (y_is_v ? u0 : v0) + o;  // x for Z, z for X
        if (has_sentinel && q == sentinel_q) odd->Row(fixed, 0)[word_index] |= block[sentinel_bit];
        const uint32_t k0 = base + q * 32;
        for (uint32_t s = 0; s < 32 && k0 + s < n; ++s) {
          if (!block[s]) continue;
          uint64_t* row = y_is_v ? parity->Row(fixed, k0 + s) : parity->Row(k0 + s, fixed);
          row[word_index] |= block[s];
        }
      }
    }
}

Status GlSliceBackend::RenderSurface(BitVolume* surface, const CancelToken& cancel) {
  if (mesh_ == nullptr) return FailedPrecondition("gl backend: no job; call Begin first");
  const glm::uvec3 dims = grid_.dims;
  const size_t row_bytes = surface->row_words() * sizeof(uint64_t);
  const size_t slab_bytes = row_bytes * dims.z;
  // Slabs of x keep the bit buffer within what one SSBO binding may address.
  GLint64 max_block = 0;
  glGetInteger64v(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &max_block);
  const size_t limit = std::min<size_t>(size_t(std::max<GLint64>(max_block, 1 << 24)), size_t(256) << 20);
  const uint32_t slab_x = uint32_t(std::clamp<size_t>(limit / slab_bytes, 1, dims.x));
  if (slab_bytes > limit) return ResourceExhausted("surface: one x slab exceeds the GPU buffer limit");
  const uint32_t triangle_count = uint32_t(mesh_->triangles.size());
  if (triangle_count == 0) return Status::Ok();

  glUseProgram(surface_program_.get());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, positions_.get());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, indices_.get());
  surface_bits_bytes_ = slab_bytes * slab_x;
  glNamedBufferData(surface_bits_.get(), GLsizeiptr(surface_bits_bytes_), nullptr, GL_DYNAMIC_READ);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, surface_bits_.get());
  glUniform3ui(glGetUniformLocation(surface_program_.get(), "dims"), dims.x, dims.y, dims.z);
  glUniform1ui(glGetUniformLocation(surface_program_.get(), "row_words32"), GLuint(surface->row_words() * 2));
  glUniform1ui(glGetUniformLocation(surface_program_.get(), "triangle_count"), triangle_count);
  const uint32_t groups = (triangle_count + 63) / 64;
  const uint32_t groups_x = std::min<uint32_t>(groups, 65535), groups_y = (groups + groups_x - 1) / groups_x;
  std::vector<uint64_t> slab;
  for (uint32_t x0 = 0; x0 < dims.x; x0 += slab_x) {
    RETURN_IF_ERROR(cancel.Check());
    const uint32_t x1 = std::min(dims.x, x0 + slab_x);
    const GLuint zero = 0;
    glClearNamedBufferData(surface_bits_.get(), GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
    glUniform1ui(glGetUniformLocation(surface_program_.get(), "x_begin"), x0);
    glUniform1ui(glGetUniformLocation(surface_program_.get(), "x_end"), x1);
    glDispatchCompute(groups_x, groups_y, 1);
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    const Clock::time_point read_start = Clock::now();
    const size_t bytes = slab_bytes * (x1 - x0);
    slab.resize(bytes / sizeof(uint64_t));
    glGetNamedBufferSubData(surface_bits_.get(), 0, GLsizeiptr(bytes), slab.data());
    readback_bytes_ += bytes;
    RETURN_IF_ERROR(CheckGlError("surface pass"));
    uint64_t* dst = surface->Row(x0, 0);
    for (size_t w = 0; w < slab.size(); ++w) dst[w] |= slab[w];
    readback_ms_ += std::chrono::duration<double, std::milli>(Clock::now() - read_start).count();
  }
  return Status::Ok();
}

uint64_t GlSliceBackend::KeptBytes() const {
  uint64_t vote = vote_staging_.capacity() * sizeof(uint64_t);
  ForEachVoteBuffer(*this, [&](const DeviceBuffer& b) { vote += b.bytes; });
  return uint64_t(kAttachments) * target_width_ * target_height_ * 16 + surface_bits_bytes_ +
         staging_.capacity() * sizeof(uint32_t) + vote;
}

void GlSliceBackend::Trim(uint64_t keep_bytes) {
  if (KeptBytes() <= keep_bytes) return;
  std::vector<uint32_t>().swap(staging_);
  if (surface_bits_bytes_ > 0) {
    glNamedBufferData(surface_bits_.get(), 16, nullptr, GL_DYNAMIC_READ);
    surface_bits_bytes_ = 0;
  }
  if (KeptBytes() > keep_bytes) {
    ForEachVoteBuffer(*this, [](DeviceBuffer& b) { b = DeviceBuffer(); });
    std::vector<uint64_t>().swap(vote_staging_);
  }
  if (KeptBytes() > keep_bytes) {
    // Deleting a texture detaches it from the framebuffer; EnsureTargets makes new ones.
    for (GlTexture& target : targets_) target = GlTexture();
    target_width_ = target_height_ = 0;
  }
}

uint64_t GlSliceBackend::TakeReadbackBytes() {
  const uint64_t bytes = readback_bytes_;
  readback_bytes_ = 0;
  return bytes;
}

double GlSliceBackend::TakeReadbackMs() {
  const double ms = readback_ms_;
  readback_ms_ = 0.0;
  return ms;
}

}  // namespace voxel::gpu
