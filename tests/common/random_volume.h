// Test helper: a reproducible random BitVolume.
#pragma once

#include <cstdint>
#include <random>

#include "common/bit_volume.h"

namespace voxel::testing {

// Each voxel solid with probability `density`, from a generator seeded with `seed`.
inline BitVolume RandomVolume(glm::uvec3 dims, uint32_t seed, double density) {
  BitVolume v(dims);
  std::mt19937 rng(seed);
  std::bernoulli_distribution solid(density);
  for (uint32_t x = 0; x < dims.x; ++x)
    for (uint32_t z = 0; z < dims.z; ++z)
      for (uint32_t y = 0; y < dims.y; ++y)
        if (solid(rng)) v.Set(x, y, z);
  return v;
}

}  // namespace voxel::testing
