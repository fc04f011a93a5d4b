#include "gpu/cpu/cpu_surface.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "gpu/parallel_for.h"
#include "gpu/cpu/triangle_box.h"
#include "gpu/voxelizer.h"

namespace voxel::gpu {
namespace {

void SetVoxelAtomic(BitVolume* v, int x, int y, int z) {
  uint64_t& word = v->Row(uint32_t(x), uint32_t(z))[y >> 6];
  std::atomic_ref<uint64_t>(word).fetch_or(uint64_t(1) << (y & 63), std::memory_order_relaxed);
}

}  // namespace

Status SurfaceVoxelsCpu(const std::vector<glm::dvec3>& positions,
                        const std::vector<glm::uvec3>& triangles, unsigned threads,
                        BitVolume* surface, BitVolume* ties, const CancelToken& cancel) {
  const glm::uvec3 dims = surface->dims();
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  std::atomic<bool> stopped{false};
  ParallelFor(triangles.size(), threads, [&](size_t b, size_t e) {
    for (size_t t = b; t < e; ++t) {
      // A large triangle alone can cover many voxels: checked often, and cheaply.
      if ((t & 255) == 0 && (stopped.load(std::memory_order_relaxed) || !cancel.Check().ok())) {
        stopped = true;
        return;
      }
      const glm::uvec3 tri = triangles[t];
      const glm::dvec3 p[3] = {positions[tri[0]], positions[tri[1]], positions[tri[2]]};
      glm::ivec3 lo, hi;
      bool outside = false;
      for (int a = 0; a < 3; ++a) {
        const double mn = std::min({p[0][a], p[1][a], p[2][a]});
        const double mx = std::max({p[0][a], p[1][a], p[2][a]});
        // Closed boxes: a triangle at x == i touches voxels i - 1 and i.
        lo[a] = int(std::max(0.0, std::ceil(mn) - 1.0));
        hi[a] = int(std::min(double(dims[a]) - 1.0, std::floor(mx)));
        if (lo[a] > hi[a]) outside = true;
      }
      if (outside) continue;
      for (int x = lo.x; x <= hi.x; ++x) {
        if (((x - lo.x) & 63) == 63 && (stopped.load(std::memory_order_relaxed) || !cancel.Check().ok())) {
          stopped = true;
          return;
        }
        for (int z = lo.z; z <= hi.z; ++z)
          for (int y = lo.y; y <= hi.y; ++y) {
            double margin = 0.0;
            const glm::dvec3 center = glm::dvec3(x, y, z) + 0.5;
            if (TriangleOverlapsBox(center, 0.5, p[0], p[1], p[2], &margin))
              SetVoxelAtomic(surface, x, y, z);
            if (ties && margin < 1e-5) SetVoxelAtomic(ties, x, y, z);
          }
      }
    }
  });
  return stopped ? cancel.Check() : Status::Ok();
}

}  // namespace voxel::gpu
