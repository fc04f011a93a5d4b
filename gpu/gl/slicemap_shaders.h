// GLSL of the XOR slicemap pass (docs/engine.md section 3; the method is the paper "Adaptable Voxelization"). One fragment per covered column sets the
// bits of every voxel whose center lies behind the crossing, within the group's clip range;
// glLogicOp(GL_XOR) turns the draw into per-column parity.
#pragma once

namespace voxel::gpu {

inline constexpr const char* kSlicemapVertexShader = R"(#version 450 core
layout(location = 0) in vec3 position;   // grid units
layout(location = 1) in uint group;
uniform ivec3 frame;                     // components that are u, v, w
uniform vec4 tile;                       // u0, v0, width, height in columns
flat out uint v_group;
out float v_depth;
void main() {
  // Snapped to the rasterizer's 1/256 subpixel grid here, exactly (power-of-two scaling), so
  // that coverage is an exact integer test the CPU reference can repeat (grid_space.h).
  float u = floor(position[frame.x] * 256.0 + 0.5) / 256.0 - tile.x;
  float v = floor(position[frame.y] * 256.0 + 0.5) / 256.0 - tile.y;
  gl_Position = vec4(u * (2.0 / tile.z) - 1.0, v * (2.0 / tile.w) - 1.0, 0.0, 1.0);
  v_depth = position[frame.z];
  v_group = group;
}
)";

// Compiled once per attachment count with "#define ATTACHMENTS n" (1..8) inserted after the
// version line, so a short axis computes and writes only the words it has.
inline constexpr const char* kSlicemapFragmentShader = R"(
flat in uint v_group;
in float v_depth;
// [group * 3 + axis]: clip range [x, y) of the toggles, z = sentinel slice (or ~0u), w unused.
layout(std430, binding = 0) readonly buffer Ranges { uvec4 ranges[]; };
// Per triangle (in draw order): [4 t] = first vertex (u, v, w frame of each axis permuted on
// use), [4 t + 1 + axis] = (dw/du, dw/dv, w_min, w_max) of its unsnapped plane; w_min > w_max
// marks a plane seen edge-on, where the interpolated depth is used instead.
layout(std430, binding = 1) readonly buffer Planes { vec4 planes[]; };
uniform int axis;
uniform int base;                        // first slice of this bit range
uniform ivec3 frame;
uniform vec4 tile;
uniform uint first_triangle;
layout(location = 0) out uvec4 o[ATTACHMENTS];

uint mask32(int lo, int hi) {
  lo = clamp(lo, 0, 32);
  hi = clamp(hi, 0, 32);
  if (lo >= hi) return 0u;
  uint upper = hi == 32 ? 0xffffffffu : ((1u << uint(hi)) - 1u);
  return upper & ~((1u << uint(lo)) - 1u);
}

uvec4 bits(int lo, int hi, int attachment) {
  int b = attachment * 128;
  return uvec4(mask32(lo - b, hi - b), mask32(lo - b - 32, hi - b - 32),
               mask32(lo - b - 64, hi - b - 64), mask32(lo - b - 96, hi - b - 96));
}

void main() {
  uvec4 range = ranges[v_group * 3u + uint(axis)];
  // The crossing on the unsnapped plane at the exact column center: snapping then only
  // decides which triangle covers a column, never the depth (see column_raster_impl.h).
  uint t = first_triangle + uint(gl_PrimitiveID);
  vec4 p0 = planes[4u * t];
  vec4 plane = planes[4u * t + 1u + uint(axis)];
  float depth = v_depth;
  if (plane.z <= plane.w) {
    vec2 column = gl_FragCoord.xy + tile.xy;
    depth = clamp(p0[frame.z] + plane.x * (column.x - p0[frame.x]) + plane.y * (column.y - p0[frame.y]),
                  plane.z, plane.w);
  }
  // Voxel k toggles when its center k + 0.5 lies at or beyond the crossing.
  float first = clamp(ceil(depth - 0.5), float(range.x), float(range.y));
  int lo = int(first) - base;
  int hi = int(range.y) - base;
  // Open groups also toggle the sentinel slice one past the grid on every crossing, so its
  // final bit is the column's crossing parity: odd means the group leaks there.
  int s = range.z == 0xffffffffu ? -1 : int(range.z) - base;
  for (int a = 0; a < ATTACHMENTS; ++a) o[a] = bits(lo, hi, a) ^ bits(s, s + 1, a);
}
)";

}  // namespace voxel::gpu
