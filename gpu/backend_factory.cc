#include "gpu/backend_factory.h"

#include <malloc.h>

#include <mutex>

#include "gpu/cpu/cpu_slice_backend.h"
#include "gpu/gl/gl_slice_backend.h"

namespace voxel::gpu {

namespace {

// llvmpipe allocates and frees large blocks on every draw, and jobs do the same with volumes.
// With glibc's defaults freed memory is trimmed from the heap top or unmapped, and the next
// allocation page-faults it back in: measured here, draws at 1024^3 took 2.4 s instead of 0.36 s.
// So freed memory stays in the process (trim threshold 1 GiB) and blocks up to 32 MiB, glibc's
// largest allowed mmap threshold, come from the heap. Bigger volumes are reused by the engine.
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
  return std::unique_ptr<SliceBackend>(std::make_unique<CpuSliceBackend>(options.cpu_threads));
}

StatusOr<BackendKind> ParseBackendKind(const std::string& text) {
  if (text == "auto") return BackendKind::kAuto;
  if (text == "gl") return BackendKind::kGl;
  if (text == "cpu") return BackendKind::kCpu;
  return InvalidArgument("backend: expected auto, gl or cpu, got '" + text + "'");
}

}  // namespace voxel::gpu
