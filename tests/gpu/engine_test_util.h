// Shared helpers for engine tests: run a job on a backend, compare volumes.
#pragma once

#include <memory>
#include <string>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/mesh.h"
#include "gpu/cpu/cpu_slice_backend.h"
#include "gpu/voxelizer.h"

namespace voxel::gpu::testing {

inline Grid FitOrDie(const Mesh& mesh, uint32_t resolution, uint32_t padding = 1) {
  GridOptions options;
  options.resolution = resolution;
  options.padding = padding;
  StatusOr<Grid> grid = FitGrid(TriangleBounds(mesh), options);
  if (!grid.ok()) std::abort();
  return grid.value();
}

inline BitVolume RunCpu(const Mesh& mesh, const Grid& grid, const VoxelizeOptions& options,
                        BitVolume* ties = nullptr, VoxelizeStats* stats = nullptr,
                        CpuPrecision precision = CpuPrecision::kExact) {
  auto backend = std::make_unique<CpuSliceBackend>(2, precision);
  backend->set_tie_sink(ties);
  Voxelizer voxelizer(std::move(backend));
  StatusOr<VoxelizeResult> result = voxelizer.Voxelize(mesh, grid, options, CancelToken());
  if (!result.ok()) std::abort();
  if (stats) *stats = result->stats;
  return std::move(result).value().volume;
}

struct Difference {
  uint64_t outside_ties = 0;  // mismatches no near-tie explains: must be 0
  uint64_t at_ties = 0;       // tolerated mismatches
};

inline Difference Compare(const BitVolume& a, const BitVolume& b, const BitVolume& ties) {
  Difference d;
  for (size_t i = 0; i < a.word_count(); ++i) {
    const uint64_t diff = a.data()[i] ^ b.data()[i];
    d.outside_ties += std::popcount(diff & ~ties.data()[i]);
    d.at_ties += std::popcount(diff & ties.data()[i]);
  }
  return d;
}

}  // namespace voxel::gpu::testing
