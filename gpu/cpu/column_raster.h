// Which columns of axis `axis` a triangle covers, and where it crosses them: the coverage rule
// of slice_backend.h (integer edge functions on the 1/256 subpixel grid, fill rule for centers
// on an edge) evaluated exactly. Shared by the CPU solid and leak computations.
#pragma once

#include <cmath>
#include <cstdint>

#include <glm/ext/vector_int3_sized.hpp>
#include <glm/vec3.hpp>

#include "common/bit_volume.h"
#include "gpu/grid_space.h"

namespace voxel::gpu {

struct ColumnHit {
  uint32_t i, j;        // column (u, v) indices
  double depth;         // crossing position along w, grid units
  double depth_tolerance;  // how far GL's float interpolation may put it
  bool on_edge;         // the center lies exactly on an edge: the fill rule decided
  bool front;           // counter-clockwise in (u, v) after snapping: normal along +w (GL front)
};

// A triangle's corners snapped to the subpixel grid in all three coordinates, and per
// coordinate the column centers its extent reaches (clamped to the grid; none when first >
// last): what rasterizing it along any axis starts from, made once when one triangle is
// rasterized along several.
struct SnappedTriangle {
  double p[3][3];              // [corner][coordinate], grid units, as given
  int64_t s[3][3];             // [corner][coordinate], subpixel units
  int64_t first[3], last[3];   // per coordinate: the centers [first, last] of its extent
};

// The corners are taken one by one, straight from where they are kept: a copy just stored on the
// stack and read back as wider loads stalls store forwarding on every triangle.
template <typename Vec>
SnappedTriangle SnapTriangle(const Vec& p0, const Vec& p1, const Vec& p2, int subpixel_bits,
                             const glm::uvec3& dims);
// The same from corners snapped already (SnapCorner): a vertex is a corner of about six
// triangles, so a job over many snaps each vertex once instead (its snapping was half of
// SnapTriangle's time on 2CylinderEngine).
inline glm::i64vec3 SnapCorner(const glm::dvec3& p, int subpixel_bits);
template <typename Vec>
SnappedTriangle SnapTriangle(const Vec& p0, const Vec& p1, const Vec& p2, const glm::i64vec3& s0,
                             const glm::i64vec3& s1, const glm::i64vec3& s2, int subpixel_bits,
                             const glm::uvec3& dims);

// Whether the triangle's snapped box holds a column center of `axis` (if not, it covers none).
constexpr bool MayCover(const SnappedTriangle& t, int axis) {
  const auto frame = AxisFrame(axis);
  return t.first[frame[0]] <= t.last[frame[0]] && t.first[frame[1]] <= t.last[frame[1]];
}

// `p` are the triangle's grid positions in (x, y, z) (float, as GL gets them, or double for
// the exact mode); in-plane coordinates are snapped to 2^-subpixel_bits; columns are limited
// to [0, nu) x [0, nv). Calls fn(const ColumnHit&, bool covered) for every covered column, and
// with covered == false for columns on an edge the fill rule gave away (ties to account).
template <typename Vec, typename Fn>
void RasterizeColumns(int axis, const Vec p[3], int subpixel_bits, uint32_t nu, uint32_t nv, Fn&& fn);
// The same, from the triangle as SnapTriangle made it on the grid's dims, with the axis known at
// compile time (its frame is then constants: a loop over many triangles per axis wants that).
// Without kTolerance the hits' depth_tolerance is 0 and fn is called for covered columns only: a
// caller that marks no near-ties skips their arithmetic (a division per triangle and axis, and a
// test per edge where one sign test per center does).
template <int kAxis, bool kTolerance = true, typename Fn>
void RasterizeColumnsAlong(const SnappedTriangle& snapped, int subpixel_bits, Fn&& fn);

// The first voxel a crossing toggles, clipped to [lo, hi]: voxel k toggles when its center
// k + 0.5 lies at or beyond the crossing, so with the fill rule every axis counts a center on a
// face as [min, max). hi means it toggles none.
inline uint32_t FirstToggledVoxel(double depth, uint32_t lo, uint32_t hi) {
  const int64_t first = CeilToInt(depth - 0.5);
  return first <= int64_t(lo) ? lo : (first >= int64_t(hi) ? hi : uint32_t(first));
}

// ORs into *ties the voxels whose value hinges on a near-tie of this hit along `axis` (n voxels
// deep): a coverage tie (center on an edge) its whole column, a depth within the hit's
// tolerance of a voxel center that voxel. Thread-safe (atomic ORs). For tests.
void MarkNearTies(int axis, const ColumnHit& hit, bool covered, uint32_t n, BitVolume* ties);

}  // namespace voxel::gpu

#include "gpu/cpu/column_raster_impl.h"
