// The GL backend's vote on the device (RenderSolid): per pass, copy and accumulate dispatches
// into per-axis device buffers, then transpose and vote dispatches, and one readback of the
// voted bits per chunk of x slabs. Draws and setup are in gl_slice_backend.cc.
#include "gpu/gl/gl_slice_backend.h"

#include <algorithm>
#include <chrono>

#include <glm/common.hpp>
#include <glm/vec2.hpp>

#include "gpu/grid_space.h"
#include "gpu/host_winding.h"
#include "gpu/voxelizer.h"

namespace voxel::gpu {
namespace {

using Clock = std::chrono::steady_clock;

}  // namespace

// The x slabs [x0, x1) of the job's grid, and per axis the columns and slices its buffers hold.
// Buffers are padded for the vote: X's columns along y (its u) and Z's rows of y (its v) to
// whole 32 x 32 transpose blocks, Y's words per column to the output's row words (Y's buffer
// becomes the output). Padding is cleared and never drawn into.
struct GlSliceBackend::VoteChunk {
  uint32_t x0 = 0, x1 = 0;
  glm::uvec2 origin[3], columns[3];  // column (u, v) of the buffer's first column; counts
  uint32_t pitch[3], rows[3];        // buffer columns along u, v (columns, padded)
  uint32_t s0[3], s1[3], words[3];
  size_t bytes[3];                   // per axis buffer
  size_t out_bytes = 0;

  VoteChunk(glm::uvec3 d, uint32_t begin, uint32_t end) : x0(begin), x1(end) {
    const uint32_t cx = x1 - x0, ny32 = (d.y + 31) / 32 * 32, row_words = 2 * ((d.y + 63) / 64);
    origin[0] = {0, 0}, columns[0] = {d.y, d.z}, s0[0] = x0, s1[0] = x1;    // X: u = y, v = z
    origin[1] = {0, x0}, columns[1] = {d.z, cx}, s0[1] = 0, s1[1] = d.y;    // Y: u = z, v = x
    origin[2] = {x0, 0}, columns[2] = {cx, d.y}, s0[2] = 0, s1[2] = d.z;    // Z: u = x, v = y
    for (int a = 0; a < 3; ++a) {
      pitch[a] = columns[a].x, rows[a] = columns[a].y;
      words[a] = (s1[a] - s0[a] + 31) / 32;
    }
    pitch[0] = ny32, rows[2] = ny32, words[1] = row_words;
    for (int a = 0; a < 3; ++a) bytes[a] = size_t(pitch[a]) * rows[a] * words[a] * 4;
    out_bytes = size_t(cx) * d.z * row_words * 4;
  }
};

namespace {

// MakeColumnMask's layout per axis: rows, and uint32 per row (rows of 64-bit words).
struct MaskShape {
  bool row_is_u;
  uint32_t rows, row_words;
  size_t bytes() const { return size_t(rows) * row_words * 4; }
};

MaskShape MaskShapeOf(int axis, glm::uvec3 d) {
  const auto frame = AxisFrame(axis);
  const uint32_t nu = d[frame[0]], nv = d[frame[1]];
  const bool row_is_u = axis == 2;
  return {row_is_u, row_is_u ? nu : nv, 2 * (((row_is_u ? nv : nu) + 63) / 64)};
}

void ClearBuffer(GLuint buffer, size_t bytes) {
  const GLuint zero = 0;
  glClearNamedBufferSubData(buffer, GL_R32UI, 0, GLsizeiptr(bytes), GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
}

// Compute writes are incoherent: make them visible to the next dispatch, clear and readback.
void ComputeBarrier() {
  glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_BUFFER_UPDATE_BARRIER_BIT);
}

double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

}  // namespace

void GlSliceBackend::EnsureBuffer(DeviceBuffer* b, size_t bytes) {
  bytes = std::max<size_t>(bytes, 16);
  if (b->bytes >= bytes) return;
  if (!b->buffer.get()) b->buffer = MakeBuffer();
  glNamedBufferData(b->buffer.get(), GLsizeiptr(bytes), nullptr, GL_DYNAMIC_COPY);
  b->bytes = bytes;
}

void GlSliceBackend::PassColumns(int axis, uint32_t pass_index, const VoteChunk& chunk,
                                 glm::uvec2* lo, glm::uvec2* hi) const {
  const PassBox& box = pass_boxes_[pass_index * 3 + axis];
  *lo = glm::max(box.lo, chunk.origin[axis]);
  *hi = glm::min(box.hi, chunk.origin[axis] + chunk.columns[axis]);
}

Status GlSliceBackend::DrawPassToDevice(int axis, uint32_t pass_index, GLenum cull,
                                        const VoteChunk& chunk, GLuint dst, bool store,
                                        GLuint totals, uint32_t* draws, const CancelToken& cancel) {
  const Pass& pass = plan_->passes[pass_index];
  const auto frame = AxisFrame(axis);
  const uint32_t n = grid_.dims[frame[2]];
  const uint32_t odd_slice = pass.open ? odd_slice_[pass.groups[0] * 3 + axis] : 0;
  RETURN_IF_ERROR(EnsureTargets(std::min(grid_.dims[frame[0]], kMaxTileSize),
                                std::min(grid_.dims[frame[1]], kMaxTileSize)));
  const uint32_t s0 = chunk.s0[axis], s1 = chunk.s1[axis];
  const PassBox& box = pass_boxes_[pass_index * 3 + axis];
  glm::uvec2 lo, hi;
  PassColumns(axis, pass_index, chunk, &lo, &hi);
  if (lo.x >= hi.x || lo.y >= hi.y) return Status::Ok();
  // The chunk's slices that the pass can toggle, in bit ranges from a word of the buffer; the
  // crossing parity (slice n - 1 or n) with the last range where the chunk reaches the grid's
  // end, as DrawPass has it, else in a range of its own.
  struct Range {
    uint32_t base, attachments;
  };
  std::vector<Range> ranges;
  const uint32_t begin = s0 + (std::max(s0, box.slice_lo) - s0) / 32 * 32;
  uint32_t end = std::min(s1, box.slice_hi);
  if (totals != 0 && s1 == n) end = std::max(end, odd_slice + 1);
  for (uint32_t base = begin; base < end; base += kBitsPerRange)
    ranges.push_back({base, std::min(kAttachments, (end - base + 127) / 128)});
  if (totals != 0 && end <= odd_slice) ranges.push_back({odd_slice, 1});
  if (ranges.empty()) return Status::Ok();
  const MaskShape mask = MaskShapeOf(axis, grid_.dims);
  const glm::uvec2 origin = chunk.origin[axis];

  for (const GlProgram& program : copy_programs_) {
    const GLuint copy = program.get();
    auto uniform = [&](const char* name) { return glGetUniformLocation(copy, name); };
    glProgramUniform2i(copy, uniform("buffer_origin"), GLint(origin.x), GLint(origin.y));
    glProgramUniform1i(copy, uniform("columns_u"), GLint(chunk.pitch[axis]));
    glProgramUniform1i(copy, uniform("words"), GLint(chunk.words[axis]));
    glProgramUniform1i(copy, uniform("store"), store ? 1 : 0);
    glProgramUniform1i(copy, uniform("mask_row_is_u"), mask.row_is_u ? 1 : 0);
    glProgramUniform1i(copy, uniform("mask_row_words"), GLint(mask.row_words));
  }
  SetDrawState(cull);
  // DrawPass's tiles, those that meet the pass's columns in the chunk, scissored to them.
  const uint32_t nu = grid_.dims[frame[0]], nv = grid_.dims[frame[1]];
  for (uint32_t v0 = lo.y / kMaxTileSize * kMaxTileSize; v0 < hi.y; v0 += kMaxTileSize)
    for (uint32_t u0 = lo.x / kMaxTileSize * kMaxTileSize; u0 < hi.x; u0 += kMaxTileSize) {
      const uint32_t w = std::min(kMaxTileSize, nu - u0), h = std::min(kMaxTileSize, nv - v0);
      const uint32_t cu0 = std::max(u0, lo.x), cv0 = std::max(v0, lo.y);
      const uint32_t cu1 = std::min(u0 + w, hi.x), cv1 = std::min(v0 + h, hi.y);
      const GLint scissor[4] = {GLint(cu0 - u0), GLint(cv0 - v0), GLint(cu1 - cu0), GLint(cv1 - cv0)};
      for (const Range& range : ranges) {
        RETURN_IF_ERROR(cancel.Check());
        DrawRange(axis, pass_index, u0, v0, w, h, range.base, range.attachments, scissor);
        if (draws) ++*draws;
        const bool has_total = totals != 0 && odd_slice >= range.base &&
                               odd_slice < range.base + range.attachments * 128;
        const GLuint copy = copy_programs_[range.attachments - 1].get();
        auto uniform = [&](const char* name) { return glGetUniformLocation(copy, name); };
        glUseProgram(copy);
        for (uint32_t a = 0; a < range.attachments; ++a) glBindTextureUnit(a, targets_[a].get());
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, dst);
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, totals != 0 ? totals : empty_.buffer.get());
        glUniform2i(uniform("tile_size"), scissor[2], scissor[3]);
        glUniform2i(uniform("texel_origin"), scissor[0], scissor[1]);
        glUniform2i(uniform("tile_origin"), GLint(cu0), GLint(cv0));
        glUniform1i(uniform("first_word"), GLint((range.base - s0) / 32));
        glUniform1i(uniform("valid_bits"), GLint(s1) - GLint(range.base));
        glUniform1i(uniform("sentinel"), has_total ? GLint(odd_slice - range.base) : -1);
        glDispatchCompute((cu1 - cu0 + 7) / 8, (cv1 - cv0 + 7) / 8, 1);
        ComputeBarrier();
      }
    }
  return CheckGlError("slicemap draw into the device vote");
}

Status GlSliceBackend::RenderChunk(const std::array<bool, 3>& axes, bool leak_aware,
                                   const VoteChunk& chunk, int mode, std::array<uint32_t, 3>* draws,
                                   double* vote_ms, const CancelToken& cancel) {
  const glm::uvec3 d = grid_.dims;
  for (int axis = 0; axis < 3; ++axis) {
    if (!axes[axis]) continue;
    const size_t bytes = chunk.bytes[axis];
    ClearBuffer(solid_[axis].buffer.get(), bytes);
    if (leak_aware) {
      ClearBuffer(full_[axis].buffer.get(), bytes);
      ClearBuffer(half_[axis].buffer.get(), bytes);
    }
    const MaskShape mask = MaskShapeOf(axis, d);
    for (uint32_t p = 0; p < plan_->passes.size(); ++p) {
      if (pass_indices_[p].second == 0) continue;
      uint32_t* axis_draws = draws ? &(*draws)[axis] : nullptr;
      if (!leak_aware || !plan_->passes[p].open) {
        RETURN_IF_ERROR(DrawPassToDevice(axis, p, GL_NONE, chunk, solid_[axis].buffer.get(),
                                         /*store=*/false, 0, axis_draws, cancel));
        continue;
      }
      // As RenderPass splits it: front faces are exits, back faces entries.
      ClearBuffer(exit_totals_.buffer.get(), mask.bytes());
      ClearBuffer(entry_totals_.buffer.get(), mask.bytes());
      RETURN_IF_ERROR(DrawPassToDevice(axis, p, GL_BACK, chunk, exits_.buffer.get(), /*store=*/true,
                                       exit_totals_.buffer.get(), axis_draws, cancel));
      RETURN_IF_ERROR(DrawPassToDevice(axis, p, GL_FRONT, chunk, entries_.buffer.get(),
                                       /*store=*/true, entry_totals_.buffer.get(), axis_draws, cancel));
      const GLuint acc = accumulate_program_.get();
      glUseProgram(acc);
      const GLuint bound[8] = {exits_.buffer.get(), entries_.buffer.get(), exit_totals_.buffer.get(),
                               entry_totals_.buffer.get(), solid_[axis].buffer.get(),
                               full_[axis].buffer.get(), half_[axis].buffer.get(),
                               leak_[axis].buffer.get()};
      for (GLuint b = 0; b < 8; ++b) glBindBufferBase(GL_SHADER_STORAGE_BUFFER, b, bound[b]);
      glm::uvec2 lo, hi;
      PassColumns(axis, p, chunk, &lo, &hi);
      if (lo.x >= hi.x || lo.y >= hi.y) continue;
      const glm::uvec2 columns = hi - lo, origin = chunk.origin[axis];
      glUniform2i(glGetUniformLocation(acc, "columns"), GLint(columns.x), GLint(columns.y));
      glUniform2i(glGetUniformLocation(acc, "box_origin"), GLint(lo.x), GLint(lo.y));
      glUniform2i(glGetUniformLocation(acc, "buffer_origin"), GLint(origin.x), GLint(origin.y));
      glUniform1i(glGetUniformLocation(acc, "pitch"), GLint(chunk.pitch[axis]));
      glUniform1i(glGetUniformLocation(acc, "words"), GLint(chunk.words[axis]));
      glUniform1i(glGetUniformLocation(acc, "valid_bits"), GLint(chunk.s1[axis] - chunk.s0[axis]));
      glUniform1i(glGetUniformLocation(acc, "mask_row_is_u"), mask.row_is_u ? 1 : 0);
      glUniform1i(glGetUniformLocation(acc, "mask_row_words"), GLint(mask.row_words));
      const uint32_t groups = uint32_t((uint64_t(columns.x) * columns.y + 63) / 64);
      const uint32_t groups_x = std::min<uint32_t>(groups, 65535);
      glDispatchCompute(groups_x, (groups + groups_x - 1) / groups_x, 1);
      ComputeBarrier();
    }
  }
  glFinish();
  const Clock::time_point vote_start = Clock::now();
  const uint32_t cx = chunk.x1 - chunk.x0, row_words = 2 * ((d.y + 63) / 64);
  // X and Z into words along y, block by block, in place.
  const GLuint transpose = transpose_program_.get();
  glUseProgram(transpose);
  for (int axis : {0, 2}) {
    if (!axes[axis]) continue;
    const uint32_t w = chunk.words[axis], yb = (d.y + 31) / 32;
    const glm::ivec3 blocks = axis == 0 ? glm::ivec3(w, yb, d.z) : glm::ivec3(w, cx, yb);
    const glm::ivec3 strides = axis == 0 ? glm::ivec3(1, 32 * w, chunk.pitch[0] * w)
                                         : glm::ivec3(1, w, 32 * cx * w);
    glUniform3i(glGetUniformLocation(transpose, "blocks"), blocks.x, blocks.y, blocks.z);
    glUniform3i(glGetUniformLocation(transpose, "strides"), strides.x, strides.y, strides.z);
    glUniform1i(glGetUniformLocation(transpose, "row_stride"), GLint(axis == 0 ? w : cx * w));
    const uint32_t groups = uint32_t((uint64_t(blocks.x) * blocks.y * blocks.z + 63) / 64);
    const uint32_t groups_x = std::min<uint32_t>(groups, 65535);
    for (DeviceBuffer* b : {&solid_[axis], &full_[axis], &half_[axis]}) {
      if (b != &solid_[axis] && !leak_aware) continue;
      glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, b->buffer.get());
      glDispatchCompute(groups_x, (groups + groups_x - 1) / groups_x, 1);
    }
  }
  ComputeBarrier();
  const GLuint vote = vote_program_.get();
  glUseProgram(vote);
  const GLuint empty = empty_.buffer.get();
  for (int a = 0; a < 3; ++a) {
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, GLuint(a), axes[a] ? solid_[a].buffer.get() : empty);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, GLuint(3 + a), leak_aware ? full_[a].buffer.get() : empty);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, GLuint(6 + a), leak_aware ? half_[a].buffer.get() : empty);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, GLuint(9 + a), leak_aware ? leak_[a].buffer.get() : empty);
  }
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 12, axes[1] ? empty : vote_out_.buffer.get());
  glUniform1i(glGetUniformLocation(vote, "mode"), mode);
  glUniform1i(glGetUniformLocation(vote, "in_place"), axes[1] ? 1 : 0);
  glUniform3i(glGetUniformLocation(vote, "dims"), GLint(cx), GLint(d.y), GLint(d.z));
  glUniform1i(glGetUniformLocation(vote, "x0"), GLint(chunk.x0));
  glUniform3i(glGetUniformLocation(vote, "words"), GLint(chunk.words[0]), GLint(chunk.words[1]),
              GLint(chunk.words[2]));
  glUniform1i(glGetUniformLocation(vote, "pitch_x"), GLint(chunk.pitch[0]));
  glUniform1i(glGetUniformLocation(vote, "row_words"), GLint(row_words));
  glUniform3i(glGetUniformLocation(vote, "mask_row_words"), GLint(MaskShapeOf(0, d).row_words),
              GLint(MaskShapeOf(1, d).row_words), GLint(MaskShapeOf(2, d).row_words));
  glDispatchCompute(row_words / 2, d.z, (cx + 31) / 32);  // row_words is even
  ComputeBarrier();
  glFinish();
  *vote_ms += MsSince(vote_start);
  return CheckGlError("device vote");
}

Status GlSliceBackend::RenderSolid(const std::array<bool, 3>& axes, SolidVote vote,
                                   const SolidRowSink& rows, bool ordered, uint32_t x_begin,
                                   uint32_t x_end, std::array<uint32_t, 3>* draws,
                                   std::map<std::string, double>* stage_ms, WindingCounts* winding,
                                   const CancelToken& cancel) {
  (void)ordered;  // rows always leave in x order, from this thread
  if (mesh_ == nullptr) return FailedPrecondition("gl backend: no job; call Begin first");
  const Clock::time_point start = Clock::now();
  const glm::uvec3 d = grid_.dims;
  const bool three = axes[0] && axes[1] && axes[2];
  const bool refine = three && vote == SolidVote::kWinding;
  int mode = three ? 0 : -1;
  for (int a = 0; a < 3 && !three; ++a)
    if (axes[a]) mode = 2 + a;
  if (mode < 0) return InvalidArgument("gl backend: RenderSolid needs one axis or all three");
  bool leak_aware = false;
  if (three && vote != SolidVote::kPlain)
    for (const Pass& pass : plan_->passes) leak_aware |= pass.open;
  if (leak_aware) mode = 1;  // with no open pass the leak-aware vote is the plain one exactly
  // The winding refinement needs the whole voted solid.
  const uint32_t begin = refine ? 0 : std::min(x_begin, d.x);
  const uint32_t end = refine ? d.x : std::min(x_end, d.x);
  if (begin >= end) return Status::Ok();

  // The widest chunk whose buffers fit: whole, else a multiple of 32 slabs, else fewer.
  const uint32_t range = end - begin;
  auto fits = [&](uint32_t cx, bool within_total) {
    const VoteChunk c(d, begin, begin + cx);
    const size_t out = axes[1] ? 0 : c.out_bytes;  // else Y's buffer is the output
    size_t largest = out, total = out, scratch = 0;
    for (int a = 0; a < 3; ++a) {
      if (!axes[a]) continue;
      largest = std::max(largest, c.bytes[a]);
      total += c.bytes[a] * (leak_aware ? 3 : 1);
      scratch = std::max(scratch, c.bytes[a]);
    }
    if (leak_aware) total += 2 * scratch;
    return largest <= max_ssbo_bytes_ && (!within_total || total <= vote_chunk_bytes_);
  };
  std::vector<uint32_t> widths{range};
  for (uint32_t w = (range - 1) / 32 * 32; w >= 32; w -= 32) widths.push_back(w);
  for (uint32_t w = std::min<uint32_t>(range - 1, 16); w >= 1; w /= 2) widths.push_back(w);
  uint32_t width = 0;
  for (uint32_t w : widths)
    if (fits(w, true)) {
      width = w;
      break;
    }
  if (width == 0 && fits(1, false)) width = 1;
  if (width == 0)
    return ResourceExhausted("gl backend: one x slab of the device vote exceeds the GPU buffer limit");

  const VoteChunk widest(d, begin, begin + width);
  for (int a = 0; a < 3; ++a) {
    if (!axes[a]) continue;
    EnsureBuffer(&solid_[a], widest.bytes[a]);
    if (!leak_aware) continue;
    EnsureBuffer(&full_[a], widest.bytes[a]);
    EnsureBuffer(&half_[a], widest.bytes[a]);
    EnsureBuffer(&exits_, widest.bytes[a]);
    EnsureBuffer(&entries_, widest.bytes[a]);
    const size_t mask_bytes = MaskShapeOf(a, d).bytes();
    EnsureBuffer(&leak_[a], mask_bytes);
    EnsureBuffer(&exit_totals_, mask_bytes);
    EnsureBuffer(&entry_totals_, mask_bytes);
    ClearBuffer(leak_[a].buffer.get(), mask_bytes);
  }
  if (!axes[1]) EnsureBuffer(&vote_out_, widest.out_bytes);
  RETURN_IF_ERROR(CheckGlError("allocating the device vote's buffers"));

  const size_t rw = (d.y + 63) / 64;
  BitVolume whole;
  if (refine) whole = BitVolume(d);
  double vote_ms = 0.0, read_ms = 0.0, winding_ms = 0.0;
  for (uint32_t x0 = begin; x0 < end; x0 += width) {
    const VoteChunk chunk(d, x0, std::min(end, x0 + width));
    RETURN_IF_ERROR(RenderChunk(axes, leak_aware, chunk, mode, draws, &vote_ms, cancel));
    const Clock::time_point read_start = Clock::now();
    vote_staging_.resize(chunk.out_bytes / sizeof(uint64_t));
    glGetNamedBufferSubData((axes[1] ? solid_[1] : vote_out_).buffer.get(), 0,
                            GLsizeiptr(chunk.out_bytes), vote_staging_.data());
    RETURN_IF_ERROR(CheckGlError("reading back the voted solid"));
    readback_bytes_ += chunk.out_bytes;
    for (uint32_t x = chunk.x0; x < chunk.x1; ++x) {
      if (!refine && (x < x_begin || x >= x_end)) continue;
      for (uint32_t z = 0; z < d.z; ++z) {
        const uint64_t* row = &vote_staging_[(size_t(x - chunk.x0) * d.z + z) * rw];
        if (refine) {
          std::copy(row, row + rw, whole.Row(x, z));
        } else {
          rows(x, z, row);
        }
      }
    }
    read_ms += MsSince(read_start);
  }
  if (refine) {
    const Clock::time_point read_start = Clock::now();
    std::array<BitVolume, 3> leaks;
    std::array<const BitVolume*, 3> leak_ptrs{nullptr, nullptr, nullptr};
    for (int a = 0; a < 3 && leak_aware; ++a) {
      leaks[a] = MakeColumnMask(a, grid_);
      const size_t bytes = leaks[a].word_count() * sizeof(uint64_t);
      glGetNamedBufferSubData(leak_[a].buffer.get(), 0, GLsizeiptr(bytes), leaks[a].data());
      readback_bytes_ += bytes;
      leak_ptrs[a] = &leaks[a];
    }
    RETURN_IF_ERROR(CheckGlError("reading back the leak masks"));
    read_ms += MsSince(read_start);
    // The slicemaps carry no crossing counts: the CPU refines, rasterizing as GL does.
    const Clock::time_point winding_start = Clock::now();
    RETURN_IF_ERROR(RefineSolidOnHost(*mesh_, *plan_, grid_, /*exact_geometry=*/false, leak_ptrs,
                                      cancel, &whole, winding));
    winding_ms = MsSince(winding_start);
    (*stage_ms)["winding"] = winding_ms;
    const Clock::time_point hand_start = Clock::now();
    for (uint32_t x = x_begin; x < std::min(x_end, d.x); ++x)
      for (uint32_t z = 0; z < d.z; ++z) rows(x, z, whole.Row(x, z));
    read_ms += MsSince(hand_start);
  }
  const double total_ms = MsSince(start) - winding_ms;
  (*stage_ms)["draw"] = total_ms - vote_ms - read_ms;
  (*stage_ms)["vote"] = vote_ms;
  (*stage_ms)["readback"] = read_ms;
  return Status::Ok();
}

}  // namespace voxel::gpu
