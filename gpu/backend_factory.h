// Picks the slice backend for a worker: GL on an EGL device when one exists, else the CPU.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common/status.h"
#include "gpu/slice_backend.h"

namespace voxel::gpu {

enum class BackendKind { kAuto, kGl, kCpu };

struct BackendOptions {
  BackendKind kind = BackendKind::kAuto;
  // EGL device choice: "auto" (hardware first, e.g. NVIDIA; then Mesa's software device),
  // "software", "hardware", or a device index as listed by eglQueryDevicesEXT; for a pool
  // also "all" or a list of indices "0,2" (see WorkerBackendOptions).
  std::string egl_device = "auto";
  unsigned cpu_threads = 0;  // CPU backend threads; 0 = hardware concurrency
  // false: the CPU backend is driven pass by pass with whole volumes, as the GL backend is,
  // instead of its crossing sweep (for comparison; same voxels).
  bool cpu_sweep = true;
  // false: the GL backend reads back every pass's slicemaps and votes on the host, instead of
  // voting on the device (for comparison; same voxels).
  bool gl_device_vote = true;
};

// kAuto: GL on a hardware EGL device (or on the device egl_device names), else the CPU
// backend, which beats a software GL device (llvmpipe) on the same cores. kGl: GL on
// egl_device ("auto" = hardware first, then software) or UNAVAILABLE with the EGL error. Must be
// called on the thread that will use the backend.
StatusOr<std::unique_ptr<SliceBackend>> CreateBackend(const BackendOptions& options);

// What an egl_device value names, read without calling EGL: one choice for every worker
// (auto, hardware, software, an index), the hardware devices ("all"), or distinct device
// indices ("0,2"). INVALID_ARGUMENT "egl_device: <what is wrong>" otherwise: "", "0,x",
// "0,,1", "0,0", "gpu0".
struct EglDeviceChoice {
  enum class Kind { kOne, kAll, kList };
  Kind kind = Kind::kOne;
  std::vector<int> indices;  // kList: as given
};
StatusOr<EglDeviceChoice> ParseEglDeviceChoice(const std::string& text);

// The options each of `workers` workers builds its backend with. "all" and lists put worker i
// on device i % n of their n devices (its egl_device becomes that index). "all" is every
// hardware device (only the NVIDIA ones where EGL lists any); with none, kGl takes the
// software device(s) and kAuto the CPU backend, as "auto" would. Other choices, and kCpu,
// give each worker `options` unchanged. Errors: ParseEglDeviceChoice's; INVALID_ARGUMENT for
// a listed index EGL does not have; UNAVAILABLE when EGL lists no device (except kAuto with
// "all", which takes the CPU). Devices beyond the first `workers` get no worker.
StatusOr<std::vector<BackendOptions>> WorkerBackendOptions(const BackendOptions& options,
                                                          size_t workers);

// "auto" | "gl" | "cpu" -> kind; INVALID_ARGUMENT otherwise.
StatusOr<BackendKind> ParseBackendKind(const std::string& text);

}  // namespace voxel::gpu
