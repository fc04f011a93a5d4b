// Template body of RasterizeColumns; include column_raster.h instead.
#pragma once

#include <algorithm>
#include <cmath>
#include <utility>

#include "gpu/grid_space.h"

namespace voxel::gpu {

// Fill rule for a center exactly on an edge of a counter-clockwise (y-up) triangle: the edge
// owns it when it goes down (a left edge) or is horizontal going right (a bottom edge). This is
// GL's top-left rule seen in y-up window coordinates, as Mesa llvmpipe applies it (matched
// exactly by gl_vs_cpu_gl_test). On a square it makes [min, max) of both plane axes inside.
inline bool EdgeOwnsTies(int64_t dx, int64_t dy) { return dy < 0 || (dy == 0 && dx > 0); }

// The centers [first, last] each coordinate's snapped extent holds, within dims.
inline void SnappedExtent(int subpixel_bits, const glm::uvec3& dims, SnappedTriangle* t) {
  // Pixel centers (i + 0.5) in subpixel units are one * i + half; an arithmetic shift floors.
  const int64_t one = int64_t(1) << subpixel_bits, half = one / 2;
  for (int k = 0; k < 3; ++k) {
    const int64_t lo = std::min({t->s[0][k], t->s[1][k], t->s[2][k]});
    const int64_t hi = std::max({t->s[0][k], t->s[1][k], t->s[2][k]});
    t->first[k] = std::max<int64_t>(0, (lo - half + one - 1) >> subpixel_bits);
    t->last[k] = std::min<int64_t>(int64_t(dims[k]) - 1, (hi - half) >> subpixel_bits);
  }
}

inline glm::i64vec3 SnapCorner(const glm::dvec3& p, int subpixel_bits) {
  const double scale = double(int64_t(1) << subpixel_bits);
  return {SnapToSubpixel(p.x, scale), SnapToSubpixel(p.y, scale), SnapToSubpixel(p.z, scale)};
}

template <typename Vec>
SnappedTriangle SnapTriangle(const Vec& p0, const Vec& p1, const Vec& p2, const glm::i64vec3& s0,
                             const glm::i64vec3& s1, const glm::i64vec3& s2, int subpixel_bits,
                             const glm::uvec3& dims) {
  SnappedTriangle t;
  for (int k = 0; k < 3; ++k) {
    t.p[0][k] = double(p0[k]);
    t.p[1][k] = double(p1[k]);
    t.p[2][k] = double(p2[k]);
    t.s[0][k] = s0[k];
    t.s[1][k] = s1[k];
    t.s[2][k] = s2[k];
  }
  SnappedExtent(subpixel_bits, dims, &t);
  return t;
}

template <typename Vec>
SnappedTriangle SnapTriangle(const Vec& p0, const Vec& p1, const Vec& p2, int subpixel_bits,
                             const glm::uvec3& dims) {
  return SnapTriangle(p0, p1, p2, SnapCorner(glm::dvec3(p0), subpixel_bits),
                      SnapCorner(glm::dvec3(p1), subpixel_bits),
                      SnapCorner(glm::dvec3(p2), subpixel_bits), subpixel_bits, dims);
}

template <int kAxis, bool kTolerance, typename Fn>
void RasterizeColumnsAlong(const SnappedTriangle& snapped, int subpixel_bits, Fn&& fn) {
  // Most triangles of a fine mesh on a coarse grid cover no column center: that is known from
  // the snapped box, before any of the plane's arithmetic.
  if (!MayCover(snapped, kAxis)) return;
  constexpr auto frame = AxisFrame(kAxis);
  const double scale = double(int64_t(1) << subpixel_bits);
  const int64_t half = int64_t(scale) / 2, one = int64_t(scale);
  const int64_t i0 = snapped.first[frame[0]], i1 = snapped.last[frame[0]];
  const int64_t j0 = snapped.first[frame[1]], j1 = snapped.last[frame[1]];
  int64_t U[3], V[3];
  double W[3];
  for (int c = 0; c < 3; ++c) {
    U[c] = snapped.s[c][frame[0]];
    V[c] = snapped.s[c][frame[1]];
    W[c] = snapped.p[c][frame[2]];
  }

  int64_t area = (U[1] - U[0]) * (V[2] - V[0]) - (V[1] - V[0]) * (U[2] - U[0]);
  if (area == 0) return;  // edge-on: no column crosses it
  const bool front = area > 0;
  if (area < 0) {
    std::swap(U[1], U[2]);
    std::swap(V[1], V[2]);
    std::swap(W[1], W[2]);
    area = -area;
  }
  // Depth comes from the unsnapped plane, so snapping moves only which columns a triangle
  // covers, never where it crosses them; clamping to the triangle's depth range keeps columns
  // that snapping added near a steep triangle's edge on the triangle.
  const double(&p)[3][3] = snapped.p;  // plain arrays: a glm vector's [] is a switch
  const glm::dvec3 q0(p[0][frame[0]], p[0][frame[1]], p[0][frame[2]]);
  const glm::dvec3 q1(p[1][frame[0]], p[1][frame[1]], p[1][frame[2]]);
  const glm::dvec3 q2(p[2][frame[0]], p[2][frame[1]], p[2][frame[2]]);
  const glm::dvec3 e1 = q1 - q0, e2 = q2 - q0;
  const double nu_ = e1.y * e2.z - e1.z * e2.y, nv_ = e1.z * e2.x - e1.x * e2.z;
  const double nw_ = e1.x * e2.y - e1.y * e2.x;
  const double w_min = std::min({W[0], W[1], W[2]}), w_max = std::max({W[0], W[1], W[2]});
  // The plane's depth slopes along u and v, once per triangle (where it is not edge-on in w).
  const double depth_du = nw_ != 0.0 ? -nu_ / nw_ : 0.0, depth_dv = nw_ != 0.0 ? -nv_ / nw_ : 0.0;
  // Depth gradient per column step, for the tolerance of GL's float interpolation.
  double slope_tolerance = 0.0;
  if constexpr (kTolerance) {
    const double inv_area = 1.0 / double(area);
    const double du = ((W[1] - W[0]) * double(V[2] - V[0]) - (W[2] - W[0]) * double(V[1] - V[0])) *
                      inv_area * scale;
    const double dv = ((W[2] - W[0]) * double(U[1] - U[0]) - (W[1] - W[0]) * double(U[2] - U[0])) *
                      inv_area * scale;
    slope_tolerance = 1e-4 * (1.0 + std::abs(du) + std::abs(dv));
  }

  int64_t dx[3], dy[3];
  bool owns[3];
  for (int e = 0; e < 3; ++e) {
    const int a = e, b = (e + 1) % 3;
    dx[e] = U[b] - U[a];
    dy[e] = V[b] - V[a];
    owns[e] = EdgeOwnsTies(dx[e], dy[e]);
  }
  auto depth_at = [&](int64_t i, int64_t j) {
    return std::clamp(q0.z + depth_du * (double(i) + 0.5 - q0.x) + depth_dv * (double(j) + 0.5 - q0.y),
                      w_min, w_max);
  };
  if constexpr (!kTolerance) {
    // Without near-ties nobody asks for the centers the fill rule gave away, so a center is one
    // test: the edge functions step by a constant per column and row, and the fill rule is a
    // bias of one (E > 0, or E == 0 on an owning edge, is E - !owns >= 0), so inside is "no sign
    // bit in their OR". A branch per edge mispredicted on most small triangles' boxes.
    int64_t bias[3], row[3], step_i[3], step_j[3];
    for (int e = 0; e < 3; ++e) {
      bias[e] = owns[e] ? 0 : 1;
      row[e] = dx[e] * (j0 * one + half - V[e]) - dy[e] * (i0 * one + half - U[e]) - bias[e];
      step_i[e] = dy[e] * one;
      step_j[e] = dx[e] * one;
    }
    for (int64_t j = j0; j <= j1; ++j) {
      int64_t f0 = row[0], f1 = row[1], f2 = row[2];
      for (int64_t i = i0; i <= i1; ++i) {
        if ((f0 | f1 | f2) >= 0) {
          const int64_t E[3] = {f0 + bias[0], f1 + bias[1], f2 + bias[2]};  // unbiased
          const double depth =
              nw_ != 0.0 ? depth_at(i, j)
                         : (double(E[1]) * W[0] + double(E[2]) * W[1] + double(E[0]) * W[2]) *
                               (1.0 / double(area));
          const bool on_edge = E[0] == 0 || E[1] == 0 || E[2] == 0;
          fn(ColumnHit{uint32_t(i), uint32_t(j), depth, 0.0, on_edge, front}, true);
        }
        f0 -= step_i[0];
        f1 -= step_i[1];
        f2 -= step_i[2];
      }
      row[0] += step_j[0];
      row[1] += step_j[1];
      row[2] += step_j[2];
    }
    return;
  }
  for (int64_t j = j0; j <= j1; ++j) {
    const int64_t py = j * one + half;
    for (int64_t i = i0; i <= i1; ++i) {
      const int64_t px = i * one + half;
      int64_t E[3];
      bool inside = true, on_edge = false;
      for (int e = 0; e < 3 && inside; ++e) {
        const int a = e;
        E[e] = dx[e] * (py - V[a]) - dy[e] * (px - U[a]);
        if (E[e] < 0 || (E[e] == 0 && !owns[e])) inside = false;
        if (E[e] == 0) on_edge = true;
      }
      if (!inside) {
        if (on_edge) fn(ColumnHit{uint32_t(i), uint32_t(j), 0.0, 0.0, true, front}, false);
        continue;
      }
      // E[e] is twice the area opposite vertex (e + 2) % 3.
      const double depth =
          nw_ != 0.0 ? depth_at(i, j)
                     : (double(E[1]) * W[0] + double(E[2]) * W[1] + double(E[0]) * W[2]) * (1.0 / double(area));
      const double tol = kTolerance ? slope_tolerance + std::abs(depth) * 0x1p-21 : 0.0;
      fn(ColumnHit{uint32_t(i), uint32_t(j), depth, tol, on_edge, front}, true);
    }
  }
}

template <typename Vec, typename Fn>
void RasterizeColumns(int axis, const Vec p[3], int subpixel_bits, uint32_t nu, uint32_t nv, Fn&& fn) {
  const auto frame = AxisFrame(axis);
  glm::uvec3 dims(1);
  dims[frame[0]] = nu;
  dims[frame[1]] = nv;
  const SnappedTriangle snapped = SnapTriangle(p[0], p[1], p[2], subpixel_bits, dims);
  switch (axis) {
    case 0: RasterizeColumnsAlong<0>(snapped, subpixel_bits, fn); break;
    case 1: RasterizeColumnsAlong<1>(snapped, subpixel_bits, fn); break;
    default: RasterizeColumnsAlong<2>(snapped, subpixel_bits, fn); break;
  }
}

}  // namespace voxel::gpu
