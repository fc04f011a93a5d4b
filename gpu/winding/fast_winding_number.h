// Generalized winding numbers of one triangle group: fast (Barill et al. 2018, "Fast Winding
// Numbers for Soups and Clouds") and exact (the reference the fast one is tested against).
//
// w(p) = sum over triangles of solid angle / (4 pi). For a closed, outward (counter-clockwise seen
// from outside) surface it is 1 inside and 0 outside; nested or overlapping closed parts add up
// (2 where two spheres overlap); open or soupy surfaces give values in between, which is why a
// voxel's inside test thresholds it (at 1/2) instead of counting ray parity.
//
// Fast: a tree of triangle clusters (median splits). Each node stores its center c (the middle of
// its box), radius r (farthest vertex from c) and the area-weighted normal moments of its
// triangles about c: the dipole sum (order 0) and the first, second and third moments (orders 1
// to 3). A node with |p - c| > beta * r is evaluated by the Taylor expansion of the dipole kernel
// about c, truncated after `order`; a near leaf by the exact (Van Oosterom-Strackee) solid angle
// of each of its triangles.
//
// Error (no rigorous bound for the sum is claimed): a node's truncation error is
// O((r/d)^(order+1)) relative to the node's own share, d = |p - c| > beta * r. What the tests
// verify (tests/gpu/winding/fast_winding_number_test.cc), max |w_fast - w_exact| over random points
// inside and outside, far and near (down to 1e-6 of the box diagonal) the surface of every tested
// mesh (spheres, torus, hemisphere, overlapping spheres, bunny, spider, test_nm, teapot, car, and
// bun_zipper when ../shared is there): <= 1e-2 with the defaults (beta 2, order 3) and <= 2e-3
// with beta 3 (measured maxima, about half of that, and timings: docs/benchmarks.md). The error
// does not grow near the surface (near leaves are exact; far nodes obey the same test), so no
// distance from it is excluded; on the surface itself w jumps, and the result is finite.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "common/status.h"

namespace voxel::gpu {

struct WindingOptions {
  double beta = 2.0;            // far when |p - c| > beta * r; must be > 1 (INVALID_ARGUMENT)
  int order = 3;                // Taylor terms after the dipole (0); 0..3 (INVALID_ARGUMENT)
  uint32_t leaf_triangles = 8;  // triangles per leaf, >= 1 (INVALID_ARGUMENT)
};

// Built once for one group, then immutable: Evaluate and EvaluateBatch are const and safe to
// call from any number of threads at once (the evaluation counter is a relaxed atomic).
class FastWindingNumber {
 public:
  // `triangles` index `positions` (any subset of a mesh: a group's subspan of a PreparedMesh);
  // both are copied, neither is kept. Zero-area triangles contribute nothing and are dropped;
  // no triangles gives w = 0 everywhere. INVALID_ARGUMENT (naming the triangle) for an index out
  // of range or a non-finite position used by a triangle, or for bad options.
  static StatusOr<std::unique_ptr<FastWindingNumber>> Create(std::span<const glm::dvec3> positions,
                                                             std::span<const glm::uvec3> triangles,
                                                             const WindingOptions& options = {});
  // The engine's float positions (gpu::PreparedMesh), widened to double on the way in.
  static StatusOr<std::unique_ptr<FastWindingNumber>> Create(std::span<const glm::vec3> positions,
                                                             std::span<const glm::uvec3> triangles,
                                                             const WindingOptions& options = {});
  ~FastWindingNumber();
  FastWindingNumber(const FastWindingNumber&) = delete;
  FastWindingNumber& operator=(const FastWindingNumber&) = delete;

  // w(p); p must be finite (NaN in, NaN out). Counts one evaluation.
  double Evaluate(const glm::dvec3& p) const;

  // out[i] = w(points[i]) over up to `threads` threads (gpu/parallel_for.h; 1 = this thread).
  // Counts points.size() evaluations with one atomic add, so prefer it in hot loops.
  // out.size() must equal points.size(): a mismatch is a crash with a message (a bug).
  void EvaluateBatch(std::span<const glm::dvec3> points, std::span<double> out,
                     unsigned threads = 1) const;

  // Evaluations since Create (single + batched), for stats.
  uint64_t evaluations() const { return evaluations_.load(std::memory_order_relaxed); }
  size_t triangle_count() const { return triangles_; }   // kept (non-zero area)
  size_t dropped_triangles() const { return dropped_; }  // zero area
  size_t node_count() const;
  size_t memory_bytes() const;  // the tree and its triangle copies

 private:
  struct Node;
  struct Expansion;
  FastWindingNumber() = default;
  template <typename Vec>
  static StatusOr<std::unique_ptr<FastWindingNumber>> Build(std::span<const Vec> positions,
                                                            std::span<const glm::uvec3> triangles,
                                                            const WindingOptions& options);
  double EvaluateUncounted(const glm::dvec3& p) const;

  // The three arrays below share one block: one allocation, and when big a mapping on huge pages
  // (first touches of 4 KiB pages were most of the build's time; see the .cc).
  struct BlockDeleter {
    size_t bytes;  // no initializer: unique_ptr's default constructor needs it trivially
    void operator()(void* block) const;
  };

  size_t triangles_ = 0;
  size_t dropped_ = 0;
  size_t nodes_count_ = 0;
  std::unique_ptr<void, BlockDeleter> block_;
  Node* nodes_ = nullptr;            // depth first; the left child follows its parent
  Expansion* expansions_ = nullptr;  // parallel to nodes_
  glm::dvec3* corners_ = nullptr;    // 3 per kept triangle, in leaf order
  alignas(64) mutable std::atomic<uint64_t> evaluations_{0};  // own cache line: many readers
};

// Solid angle of triangle (a, b, c) seen from p (Van Oosterom-Strackee), in steradians, in
// (-2 pi, 2 pi]: positive when p is behind the triangle (counter-clockwise a, b, c seen from the
// front). Finite for every finite p: 0 on a vertex, some value of the range on an edge or the
// face (where w jumps).
double TriangleSolidAngle(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c,
                          const glm::dvec3& p);

// The reference: w(p) summed exactly over every triangle, O(triangles) per point. Indices must
// be in range (checked: out of range is a crash with a message).
double ExactWindingNumber(std::span<const glm::dvec3> positions,
                          std::span<const glm::uvec3> triangles, const glm::dvec3& p);

}  // namespace voxel::gpu
