#include "gpu/backend_factory.h"

#include <malloc.h>

#include <mutex>

#include "gpu/cpu/cpu_slice_backend.h"
#include "gpu/gl/gl_slice_backend.h"

namespace voxel::gpu {

namespace {

// Large blocks freed by llvmpipe's draws and by jobs stay mapped, so the next allocation does not
// page-fault them back in (the figures: docs/engine.md, section 7). 32 MiB is glibc's largest
// mmap threshold; bigger volumes are reused by the engine.
void KeepLargeAllocationsMapped() {
  static std::once_flag once;
  std::call_once(once, [] {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
  });
}

}  // namespace

StatusOr<std::unique_ptr<SliceBackend>> CreateBackend(const BackendOptions& options) {
  KeepLargeAllocationsMapped();
  // kAuto with the default device takes GL on hardware only: on a software-only EGL device
  // (llvmpipe) the CPU backend measured 2 to 4 times faster (docs/benchmarks.md).
  const bool auto_device = options.egl_device == "auto";
  const std::string device =
      options.kind == BackendKind::kAuto && auto_device ? "hardware" : options.egl_device;
  if (options.kind != BackendKind::kCpu) {
    StatusOr<std::unique_ptr<GlSliceBackend>> gl = GlSliceBackend::Create(device);
    if (gl.ok()) return std::unique_ptr<SliceBackend>(std::move(gl).value());
    if (options.kind == BackendKind::kGl) return gl.status();
  }
  auto cpu = std::make_unique<CpuSliceBackend>(options.cpu_threads);
  cpu->set_sweep(options.cpu_sweep);
  return std::unique_ptr<SliceBackend>(std::move(cpu));
}

StatusOr<BackendKind> ParseBackendKind(const std::string& text) {
  if (text == "auto") return BackendKind::kAuto;
  if (text == "gl") return BackendKind::kGl;
  if (text == "cpu") return BackendKind::kCpu;
  return InvalidArgument("backend: expected auto, gl or cpu, got '" + text + "'");
}

}  // namespace voxel::gpu
