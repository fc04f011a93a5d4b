// GLSL of the conservative surface pass: one invocation per triangle tests every voxel of its
// bounding box with the separating axis test (in double precision, the CPU reference's math)
// and atomically ORs hits into a bit-packed buffer laid out like BitVolume (rows of y bits).
#pragma once

namespace voxel::gpu {

inline constexpr const char* kSurfaceComputeShader = R"(#version 450 core
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Positions { float positions[]; };  // xyz, grid units
layout(std430, binding = 1) readonly buffer Triangles { uint triangles[]; };
layout(std430, binding = 2) buffer Bits { uint bits[]; };
uniform uvec3 dims;
uniform uint row_words32;      // 32-bit words per (x, z) row
uniform uint triangle_count;
uniform uint x_begin;          // this dispatch covers the slab x in [x_begin, x_end)
uniform uint x_end;

double decisive;
dvec3 v0, v1, v2;

void test_axis(dvec3 axis) {
  double len = length(axis);
  if (len == 0.0lf) return;
  double p0 = dot(v0, axis), p1 = dot(v1, axis), p2 = dot(v2, axis);
  double r = 0.5lf * (abs(axis.x) + abs(axis.y) + abs(axis.z));
  double lo = min(p0, min(p1, p2)), hi = max(p0, max(p1, p2));
  decisive = max(decisive, max(lo - r, -r - hi) / len);
}

dvec3 vertex(uint i) {
  return dvec3(positions[3u * i], positions[3u * i + 1u], positions[3u * i + 2u]);
}

void main() {
  uint t = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
  if (t >= triangle_count) return;
  dvec3 a = vertex(triangles[3u * t]), b = vertex(triangles[3u * t + 1u]), c = vertex(triangles[3u * t + 2u]);
  dvec3 mn = min(a, min(b, c)), mx = max(a, max(b, c));
  // Closed boxes: a triangle at x == i touches voxels i - 1 and i.
  ivec3 lo = ivec3(max(dvec3(0.0lf), ceil(mn) - 1.0lf));
  ivec3 hi = ivec3(min(dvec3(dims) - 1.0lf, floor(mx)));
  lo.x = max(lo.x, int(x_begin));
  hi.x = min(hi.x, int(x_end) - 1);
  for (int x = lo.x; x <= hi.x; ++x)
    for (int z = lo.z; z <= hi.z; ++z)
      for (int y = lo.y; y <= hi.y; ++y) {
        dvec3 center = dvec3(x, y, z) + 0.5lf;
        v0 = a - center; v1 = b - center; v2 = c - center;
        dvec3 e0 = v1 - v0, e1 = v2 - v1, e2 = v0 - v2;
        decisive = -1.0e300lf;
        for (int i = 0; i < 3; ++i) {
          dvec3 unit = dvec3(0.0lf);
          unit[i] = 1.0lf;
          test_axis(unit);
          test_axis(cross(unit, e0));
          test_axis(cross(unit, e1));
          test_axis(cross(unit, e2));
        }
        test_axis(cross(e0, e1));
        if (decisive <= 0.0lf) {
          uint row = (uint(x) - x_begin) * dims.z + uint(z);
          atomicOr(bits[row * row_words32 + (uint(y) >> 5)], 1u << (uint(y) & 31u));
        }
      }
}
)";

}  // namespace voxel::gpu
