// A worker's first job, before the server serves: a built-in sphere voxelized and dropped, so
// that the first client's job finds what later jobs find (the sweep's buffers faulted in, the
// helper threads started, glibc's arenas grown; on GL the shaders compiled), as Triton's
// model warm-up does for its models. Without it a fresh server's first bun_zipper job at
// 1024^3 sent its first runs at 51-57% of the call against 31-44% for later jobs: the kernel
// zeroing the buffers' first pages on one thread (docs/benchmarks.md, "A fresh server's first
// job").
#pragma once

#include <cstdint>
#include <functional>
#include <optional>

#include "common/grid.h"
#include "common/mesh.h"
#include "common/status.h"
#include "gpu/voxelizer.h"

namespace voxel::server {

struct WarmupOptions {
  uint32_t resolution = 0;  // the warm-up grid's longest side at most; 0: no warm-up
  // What the worker keeps between jobs (gpu::Voxelizer::TrimKept). The warm-up's grid is
  // halved until the job's estimated memory fits it: a larger job's buffers would be given
  // back after it anyway, and it then holds no more than the budget already sets aside.
  uint64_t keep_bytes = 0;
  bool cpu_sweep = true;      // the CPU backend's sweep is on (gpu::BackendOptions::cpu_sweep)
  unsigned cpu_threads = 1;   // its threads, for the estimate
};

// The sphere: closed, 65,024 triangles, radius 1 at the origin.
Mesh WarmupSphere();

// The warm-up grid for `voxelizer`'s backend: the largest of resolution, resolution / 2, ...
// (down to 16) whose job's estimated memory fits keep_bytes; nullopt when none does or
// resolution is 0.
std::optional<Grid> WarmupGrid(const Mesh& sphere, const WarmupOptions& options,
                               const gpu::Voxelizer& voxelizer);

// The warm-up for gpu::ContextPoolOptions::warm_up, or null when resolution is 0. It runs the
// job with the default options (grouped, leak-aware, solid), drops the slabs and trims the
// worker to keep_bytes; its status is the job's.
std::function<Status(gpu::Voxelizer&)> MakeWorkerWarmup(const WarmupOptions& options);

}  // namespace voxel::server
