// In-place transpose of a 64x64 bit matrix: afterwards bit j of a[i] is what bit i of a[j]
// was. Used to turn slicemap texels (bits along the scan axis) into volume rows (bits along y).
#pragma once

#include <cstdint>

namespace voxel::gpu {

inline void Transpose64(uint64_t a[64]) {
  uint64_t mask = 0x00000000FFFFFFFFull;
  for (int j = 32; j != 0; j >>= 1, mask ^= mask << j)
    for (int k = 0; k < 64; k = ((k | j) + 1) & ~j) {
      const uint64_t t = ((a[k] >> j) ^ a[k | j]) & mask;
      a[k] ^= t << j;
      a[k | j] ^= t;
    }
}

}  // namespace voxel::gpu
