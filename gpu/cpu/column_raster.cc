#include "gpu/cpu/column_raster.h"

#include <atomic>

namespace voxel::gpu {

void MarkNearTies(int axis, const ColumnHit& hit, bool covered, uint32_t n, BitVolume* ties) {
  const auto frame = AxisFrame(axis);
  auto mark = [&](uint32_t k) {
    glm::uvec3 c;
    c[frame[0]] = hit.i;
    c[frame[1]] = hit.j;
    c[frame[2]] = k;
    const uint64_t bit = (uint64_t(c.x) * ties->dims().z + c.z) * ties->row_words() * 64 + c.y;
    std::atomic_ref<uint64_t>(ties->data()[bit >> 6])
        .fetch_or(uint64_t(1) << (bit & 63), std::memory_order_relaxed);
  };
  if (hit.on_edge)
    for (uint32_t k = 0; k < n; ++k) mark(k);
  if (!covered) return;
  const double nearest = std::floor(hit.depth) + 0.5;
  const double k = nearest - 0.5;
  if (std::abs(hit.depth - nearest) <= hit.depth_tolerance && k >= 0 && k < n) mark(uint32_t(k));
}

}  // namespace voxel::gpu
