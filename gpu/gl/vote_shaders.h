// GLSL of the device vote (docs/engine.md section 3): the passes' slicemaps are accumulated into
// per-axis bit buffers on the device and voted there, so that only the final bits are read back.
//
// Per-axis buffers ("column layout"): one column of the axis's (u, v) plane after another,
// u fastest, each column ceil(slices / 32) uint32 words with bit s of the column at slice
// s0 + s (s0: the buffer's first slice along the axis); padded for the vote as
// GlSliceBackend::VoteChunk says (X: columns along y, Z: rows of y, to whole 32-row blocks; Y:
// words per column to the output's row words). Column masks (leak, crossing totals)
// use MakeColumnMask's layout (gpu/slice_backend.h) as uint32 pairs: X and Y rows v, bits u;
// Z rows u, bits v. The output is BitVolume's layout: rows (x, z) of y bits, 2 uint32 per word.
#pragma once

#include <cstdint>
#include <string>

namespace voxel::gpu {

// One bit range of a drawn slicemap tile into a column-layout buffer: ORed (or stored, for the
// scratch of a split pass), masked to the buffer's slices; the crossing-parity slice, when the
// range holds it, ORed into a column mask. One invocation per texel.
// Compiled once per attachment count with "#define ATTACHMENTS n" (1..8) inserted after the
// version line, so that the loops unroll and every sampler index is a constant.
inline constexpr const char* kCopySlicemapShader = R"(
layout(local_size_x = 8, local_size_y = 8) in;
uniform usampler2D slices[8];    // the framebuffer's attachments
layout(std430, binding = 0) buffer Dst { uint dst[]; };
layout(std430, binding = 1) buffer Totals { uint totals[]; };
uniform ivec2 tile_size;         // texels copied
uniform ivec2 texel_origin;      // the first of them
uniform ivec2 tile_origin;       // its column (u, v)
uniform ivec2 buffer_origin;     // column (u, v) of the buffer's first column
uniform int columns_u;           // buffer columns along u (its pitch)
uniform int words;               // buffer words per column
uniform int first_word;          // buffer word of the range's first slice
uniform int valid_bits;          // slices of the range that lie in the buffer (<= 0: none)
uniform int store;               // 1: overwrite, 0: OR
uniform int sentinel;            // the crossing-parity slice within the range, or -1
uniform int mask_row_is_u;
uniform int mask_row_words;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= tile_size.x || p.y >= tile_size.y) return;
  ivec2 col = tile_origin + p;
  int index = ((col.y - buffer_origin.y) * columns_u + (col.x - buffer_origin.x)) * words + first_word;
  uvec4 t[ATTACHMENTS];
  for (int a = 0; a < ATTACHMENTS; ++a) t[a] = texelFetch(slices[a], texel_origin + p, 0);
  if (sentinel >= 0) {
    int q = sentinel / 32;
    if (((t[q / 4][q % 4] >> uint(sentinel % 32)) & 1u) != 0u) {
      int row = mask_row_is_u != 0 ? col.x : col.y, bit = mask_row_is_u != 0 ? col.y : col.x;
      atomicOr(totals[row * mask_row_words + bit / 32], 1u << uint(bit % 32));
    }
  }
  for (int a = 0; a < ATTACHMENTS; ++a) {
    for (int c = 0; c < 4; ++c) {
      int q = a * 4 + c;
      uint word = t[a][c];
      int left = valid_bits - q * 32;
      if (left <= 0) continue;
      if (left < 32) word &= (1u << uint(left)) - 1u;
      if (store != 0) {
        dst[index + q] = word;
      } else if (word != 0u) {
        dst[index + q] |= word;
      }
    }
  }
}
)";

// An open pass drawn as exits and entries (both column layout, with their crossing totals) into
// the axis's solid, leak, full and half: gpu/vote.h's AccumulateOpenPass, column by column.
inline constexpr const char* kAccumulateOpenShader = R"(#version 450 core
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Exits { uint exits[]; };
layout(std430, binding = 1) readonly buffer Entries { uint entries[]; };
layout(std430, binding = 2) readonly buffer ExitTotals { uint exit_totals[]; };
layout(std430, binding = 3) readonly buffer EntryTotals { uint entry_totals[]; };
layout(std430, binding = 4) buffer Solid { uint solid[]; };
layout(std430, binding = 5) buffer Full { uint full[]; };
layout(std430, binding = 6) buffer Halves { uint halves[]; };
layout(std430, binding = 7) buffer Leak { uint leak[]; };
uniform ivec2 columns;           // the columns accumulated (the pass's box), along u, v
uniform ivec2 box_origin;        // the first of them
uniform ivec2 buffer_origin;     // column (u, v) of the buffer's first column
uniform int pitch;               // buffer columns along u
uniform int words;
uniform int valid_bits;          // slices per column
uniform int mask_row_is_u;
uniform int mask_row_words;

void main() {
  int i = int(gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u);
  if (i >= columns.x * columns.y) return;
  ivec2 col = box_origin + ivec2(i % columns.x, i / columns.x);
  int row = mask_row_is_u != 0 ? col.x : col.y, bit = mask_row_is_u != 0 ? col.y : col.x;
  int mi = row * mask_row_words + bit / 32;
  uint mb = 1u << uint(bit % 32);
  uint te = (exit_totals[mi] & mb) != 0u ? ~0u : 0u;
  uint tn = (entry_totals[mi] & mb) != 0u ? ~0u : 0u;
  int base = ((col.y - buffer_origin.y) * pitch + (col.x - buffer_origin.x)) * words;
  if (te == tn) {
    for (int w = 0; w < words; ++w) {
      uint parity = exits[base + w] ^ entries[base + w];
      if (parity != 0u) solid[base + w] |= parity;
    }
    return;
  }
  // A leak: the group abstains and estimates its winding number from both ends of the column.
  atomicOr(leak[mi], mb);
  for (int w = 0; w < words; ++w) {
    int left = valid_bits - 32 * w;
    uint valid = left >= 32 ? ~0u : (left <= 0 ? 0u : (1u << uint(left)) - 1u);
    uint e = exits[base + w], n = entries[base + w];
    uint e_after = te ^ e, n_after = tn ^ n;
    uint before_plus = n & ~e, before_zero = ~(n ^ e);
    uint after_plus = e_after & ~n_after, after_zero = ~(e_after ^ n_after);
    full[base + w] |= before_plus & after_plus & valid;
    halves[base + w] |= ((before_plus & after_zero) | (before_zero & after_plus)) & valid;
  }
}
)";

// In-place transpose of 32 x 32 bit blocks of one X or Z buffer, so that the vote reads output
// words directly: block rows are the 32 columns at y = 32 b1 + j (buffers are padded to whole
// blocks of y), and afterwards row j holds, for the j-th slice of the block's word, its bits
// along y. One invocation per block, in registers (no barriers: they are slow on llvmpipe).
// "#define SWAPS" (the unrolled steps of TransposeSwaps) is inserted after the version line.
inline constexpr const char* kTransposeShader = R"(
layout(local_size_x = 64) in;
layout(std430, binding = 0) buffer Bits { uint bits[]; };
uniform ivec3 blocks;            // block counts: words, b1, b2
uniform ivec3 strides;           // index step per block word, b1, b2
uniform int row_stride;          // index step between the block's rows

void main() {
  int i = int(gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u);
  if (i >= blocks.x * blocks.y * blocks.z) return;
  int b0 = i % blocks.x, b1 = (i / blocks.x) % blocks.y, b2 = i / (blocks.x * blocks.y);
  int base = b0 * strides.x + b1 * strides.y + b2 * strides.z;
  uint a[32];
  uint seen = 0u;
  for (int j = 0; j < 32; ++j) {
    a[j] = bits[base + j * row_stride];
    seen |= a[j];
  }
  if (seen == 0u) return;
  uint t;
  SWAPS
  for (int j = 0; j < 32; ++j) bits[base + j * row_stride] = a[j];
}
)";

// The standard five masked-swap steps of a 32 x 32 bit transpose (gpu/gl/bit_transpose.h), as
// GLSL statements on a[] and t with constant indices, so that a[] stays in registers.
inline std::string TransposeSwaps() {
  std::string s;
  uint32_t mask = 0x0000FFFFu;
  for (int j = 16; j != 0; j >>= 1, mask ^= mask << j)
    for (int k = 0; k < 32; k = ((k | j) + 1) & ~j) {
      const std::string m = std::to_string(mask) + "u", a = "a[" + std::to_string(k) + "]",
                        b = "a[" + std::to_string(k | j) + "]", sj = std::to_string(j);
      s += "t = ((" + a + " >> " + sj + ") ^ " + b + ") & " + m + "; " + a + " ^= t << " + sj +
           "; " + b + " ^= t; ";
    }
  return s;
}

// The vote of gpu/vote.h over a chunk of x slabs, one output word (32 y bits of a row (x, z))
// per invocation, after kTransposeShader has made X and Z buffers hold words along y. The
// output is Y's buffer itself where Y votes (its words are padded to the output's row words
// and each invocation reads and writes only its own word), else a buffer of its own.
inline constexpr const char* kVoteShader = R"(#version 450 core
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer SolidX { uint solid_x[]; };
layout(std430, binding = 1) buffer SolidY { uint solid_y[]; };
layout(std430, binding = 2) readonly buffer SolidZ { uint solid_z[]; };
layout(std430, binding = 3) readonly buffer FullX { uint full_x[]; };
layout(std430, binding = 4) readonly buffer FullY { uint full_y[]; };
layout(std430, binding = 5) readonly buffer FullZ { uint full_z[]; };
layout(std430, binding = 6) readonly buffer HalfX { uint half_x[]; };
layout(std430, binding = 7) readonly buffer HalfY { uint half_y[]; };
layout(std430, binding = 8) readonly buffer HalfZ { uint half_z[]; };
layout(std430, binding = 9) readonly buffer LeakX { uint leak_x[]; };
layout(std430, binding = 10) readonly buffer LeakY { uint leak_y[]; };
layout(std430, binding = 11) readonly buffer LeakZ { uint leak_z[]; };
layout(std430, binding = 12) writeonly buffer Out { uint out_bits[]; };
uniform int mode;                // 0: 2 of 3; 1: leak-aware; 2 + a: axis a alone
uniform int in_place;            // 1: the output is solid_y
uniform ivec3 dims;              // the chunk's x slabs, ny, nz
uniform int x0;                  // the chunk's first x (rows of the Y and Z masks)
uniform ivec3 words;             // words per column of the X, Y, Z buffers
uniform int pitch_x;             // X buffer columns along y
uniform int row_words;           // uint32 per output row
uniform ivec3 mask_row_words;    // uint32 per row of the X, Y, Z masks

uint majority(uint a, uint b, uint c) { return (a & b) | (a & c) | (b & c); }

void main() {
  // x within its word fastest, then y words, z, x words: neighbours read neighbouring rows of
  // the transposed X and Z blocks, and a block's lines stay cached until its last word is read.
  // (A grid rather than divisions: llvmpipe divides lane by lane.)
  int cx = dims.x, ny = dims.y, nz = dims.z;
  int xl = int(gl_GlobalInvocationID.z) * 32 + int(gl_GlobalInvocationID.x & 31u);
  int yw = int(gl_GlobalInvocationID.x >> 5u), z = int(gl_GlobalInvocationID.y);
  if (xl >= cx) return;
  int o = (xl * nz + z) * row_words + yw;
  int left = ny - yw * 32;
  uint r = 0u;
  if (left > 0) {
    bool aware = mode == 1;
    uint s[3] = uint[3](0u, 0u, 0u), f[3] = uint[3](0u, 0u, 0u), h[3] = uint[3](0u, 0u, 0u);
    uint l[3] = uint[3](0u, 0u, 0u);
    if (mode < 2 || mode == 2) {  // X: the transposed block row of x within its word
      int k = (z * pitch_x + yw * 32 + (xl & 31)) * words.x + (xl >> 5);
      s[0] = solid_x[k];
      if (aware) l[0] = leak_x[z * mask_row_words.x + yw];
      if (l[0] != 0u) f[0] = full_x[k], h[0] = half_x[k];  // full and half count only in leaks
    }
    if (mode < 2 || mode == 3) {  // Y: the row's own word
      int k = (xl * nz + z) * words.y + yw;
      s[1] = solid_y[k];
      if (aware) l[1] = ((leak_y[(x0 + xl) * mask_row_words.y + z / 32] >> uint(z % 32)) & 1u) != 0u ? ~0u : 0u;
      if (l[1] != 0u) f[1] = full_y[k], h[1] = half_y[k];
    }
    if (mode < 2 || mode == 4) {  // Z: the transposed block row of z within its word
      int k = ((yw * 32 + (z & 31)) * cx + xl) * words.z + (z >> 5);
      s[2] = solid_z[k];
      if (aware) l[2] = leak_z[(x0 + xl) * mask_row_words.z + yw];
      if (l[2] != 0u) f[2] = full_z[k], h[2] = half_z[k];
    }
    if (mode >= 2) {
      r = s[mode - 2];
    } else if (mode == 0) {
      r = majority(s[0], s[1], s[2]);
    } else {  // LeakAwareVoteWord
      uint known[3], fv[3], hv[3];
      for (int k = 0; k < 3; ++k) {
        known[k] = s[k] | ~l[k];
        fv[k] = s[k] | (~known[k] & f[k]);
        hv[k] = ~known[k] & ~f[k] & h[k];
      }
      uint two_known = majority(known[0], known[1], known[2]);
      uint all_known = known[0] & known[1] & known[2];
      uint by_known = majority(s[0], s[1], s[2]) | ((s[0] | s[1] | s[2]) & ~all_known);
      uint by_estimate = majority(fv[0], fv[1], fv[2]) | ((fv[0] | fv[1] | fv[2]) & (hv[0] | hv[1] | hv[2])) |
                         (hv[0] & hv[1] & hv[2]);
      r = (two_known & by_known) | (~two_known & by_estimate);
    }
    r &= left >= 32 ? ~0u : (1u << uint(left)) - 1u;
  }
  if (in_place != 0) {
    solid_y[o] = r;
  } else {
    out_bits[o] = r;
  }
}
)";

}  // namespace voxel::gpu
