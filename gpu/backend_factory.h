// Picks the slice backend for a worker: GL on an EGL device when one exists, else the CPU.
#pragma once

#include <memory>
#include <string>

#include "common/status.h"
#include "gpu/slice_backend.h"

namespace voxel::gpu {

enum class BackendKind { kAuto, kGl, kCpu };

struct BackendOptions {
  BackendKind kind = BackendKind::kAuto;
  // EGL device choice: "auto" (hardware first, e.g. NVIDIA; then Mesa's software device),
  // "software", "hardware", or a device index as listed by eglQueryDevicesEXT.
  std::string egl_device = "auto";
  unsigned cpu_threads = 0;  // CPU backend threads; 0 = hardware concurrency
  // false: the CPU backend is driven pass by pass with whole volumes, as the GL backend is,
  // instead of its crossing sweep (for comparison; same voxels).
  bool cpu_sweep = true;
};

// kAuto: GL on a hardware EGL device (or on the device egl_device names), else the CPU
// backend, which beats a software GL device (llvmpipe) on the same cores. kGl: GL on
// egl_device ("auto" = hardware first, then software) or UNAVAILABLE with the EGL error. Must be
// called on the thread that will use the backend.
StatusOr<std::unique_ptr<SliceBackend>> CreateBackend(const BackendOptions& options);

// "auto" | "gl" | "cpu" -> kind; INVALID_ARGUMENT otherwise.
StatusOr<BackendKind> ParseBackendKind(const std::string& text);

}  // namespace voxel::gpu
