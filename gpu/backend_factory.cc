#include "gpu/backend_factory.h"

#include "gpu/cpu_slice_backend.h"
#include "gpu/gl_slice_backend.h"

namespace voxel::gpu {

StatusOr<std::unique_ptr<SliceBackend>> CreateBackend(const BackendOptions& options) {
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
