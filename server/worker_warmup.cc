#include "server/worker_warmup.h"

#include <chrono>
#include <memory>

#include <spdlog/spdlog.h>

#include "common/uv_sphere.h"
#include "gpu/job_memory.h"
#include "gpu/slice_backend.h"

namespace voxel::server {
namespace {

constexpr uint32_t kRings = 128, kSegments = 256;
constexpr uint32_t kSmallestWarmup = 16;

}  // namespace

Mesh WarmupSphere() { return MakeUvSphere(glm::dvec3(0.0), 1.0, kSegments, kRings); }

std::optional<Grid> WarmupGrid(const Mesh& sphere, const WarmupOptions& options,
                               const gpu::Voxelizer& voxelizer) {
  gpu::EngineMemory engine;
  // As the server's admission models it (server.cc): the sweep only on our CPU backend.
  engine.sweep = options.cpu_sweep && voxelizer.backend().Name() == "cpu";
  engine.threads = options.cpu_threads;
  const Box3 bounds = TriangleBounds(sphere);
  for (uint32_t resolution = options.resolution; resolution >= kSmallestWarmup; resolution /= 2) {
    GridOptions grid_options;
    grid_options.resolution = resolution;
    grid_options.max_dim = resolution;
    grid_options.max_voxels = UINT64_MAX;
    StatusOr<Grid> grid = FitGrid(bounds, grid_options);
    if (!grid.ok()) return std::nullopt;
    if (gpu::EstimateEngineBytes(sphere, grid.value(), gpu::VoxelizeOptions(), engine) <=
        options.keep_bytes)
      return grid.value();
  }
  return std::nullopt;
}

std::function<Status(gpu::Voxelizer&)> MakeWorkerWarmup(const WarmupOptions& options) {
  if (options.resolution == 0) return nullptr;
  auto sphere = std::make_shared<const Mesh>(WarmupSphere());
  return [options, sphere](gpu::Voxelizer& voxelizer) -> Status {
    const std::optional<Grid> grid = WarmupGrid(*sphere, options, voxelizer);
    if (!grid) {
      spdlog::info("worker warm-up skipped: no grid of {}^3 down to {}^3 fits the {} MiB a "
                   "worker keeps", options.resolution, kSmallestWarmup, options.keep_bytes >> 20);
      return Status::Ok();
    }
    const auto start = std::chrono::steady_clock::now();
    static const gpu::CancelToken kNever;
    StatusOr<gpu::VoxelizeStats> stats = voxelizer.VoxelizeSlabs(
        *sphere, *grid, gpu::VoxelizeOptions(), kNever,
        [](uint32_t, const BitVolume&) { return Status::Ok(); });
    voxelizer.TrimKept(options.keep_bytes);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (!stats.ok()) {
      spdlog::warn("worker warm-up ({}x{}x{}) failed: {}", grid->dims.x, grid->dims.y,
                   grid->dims.z, stats.status().ToString());
      return stats.status();
    }
    spdlog::info("worker warm-up: {}x{}x{} in {:.0f} ms, {} MiB kept", grid->dims.x, grid->dims.y,
                 grid->dims.z, ms, voxelizer.KeptBytes() >> 20);
    return Status::Ok();
  };
}

}  // namespace voxel::server
