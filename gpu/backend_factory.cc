#include "gpu/backend_factory.h"

#include <malloc.h>

#include <mutex>

#include "gpu/cpu_slice_backend.h"
#include "gpu/gl_slice_backend.h"

namespace voxel::gpu {

namespace {

// Jobs allocate and free volumes of up to hundreds of MiB, and so does llvmpipe per draw. With
// glibc's defaults each such block is a fresh mmap that is page-faulted in and unmapped on free
// (and the heap top is trimmed), which measured several times slower draws and volume setup.
// Keeping freed memory in the process costs RSS up to the largest job, not more.
void KeepLargeAllocationsMapped() {
  static std::once_flag once;
  std::call_once(once, [] {
    mallopt(M_MMAP_THRESHOLD, 1 << 30);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
  });
}

}  // namespace

StatusOr<std::unique_ptr<SliceBackend>> CreateBackend(const BackendOptions& options) {
  KeepLargeAllocationsMapped();
  if (options.kind != BackendKind::kCpu) {
    StatusOr<std::unique_ptr<GlSliceBackend>> gl = GlSliceBackend::Create(options.egl_device);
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
