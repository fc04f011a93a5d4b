#include "gpu/backend_factory.h"

#include <malloc.h>

#include <algorithm>
#include <cstdlib>
#include <mutex>
#include <set>

#include "gpu/cpu/cpu_slice_backend.h"
#include "gpu/gl/egl_display.h"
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
    if (gl.ok()) {
      gl.value()->set_device_vote(options.gl_device_vote);
      return std::unique_ptr<SliceBackend>(std::move(gl).value());
    }
    if (options.kind == BackendKind::kGl) return gl.status();
  }
  auto cpu = std::make_unique<CpuSliceBackend>(options.cpu_threads);
  cpu->set_sweep(options.cpu_sweep);
  return std::unique_ptr<SliceBackend>(std::move(cpu));
}

StatusOr<EglDeviceChoice> ParseEglDeviceChoice(const std::string& text) {
  const std::string expected =
      "expected auto, hardware, software, all, an index or distinct indices such as 0,2";
  EglDeviceChoice choice;
  if (text == "auto" || text == "hardware" || text == "software") return choice;
  if (text == "all") {
    choice.kind = EglDeviceChoice::Kind::kAll;
    return choice;
  }
  if (text.empty()) return InvalidArgument("egl_device: empty; " + expected);
  std::set<int> seen;
  for (size_t begin = 0; begin <= text.size();) {
    const size_t comma = std::min(text.find(',', begin), text.size());
    const std::string item = text.substr(begin, comma - begin);
    const bool digits = !item.empty() && item.size() <= 6 &&
                        std::all_of(item.begin(), item.end(), [](char c) { return c >= '0' && c <= '9'; });
    if (!digits)
      return InvalidArgument("egl_device: '" + item + "' is not a device index; " + expected +
                             ", got '" + text + "'");
    const int index = std::atoi(item.c_str());
    if (!seen.insert(index).second)
      return InvalidArgument("egl_device: device " + item + " is listed twice in '" + text + "'");
    choice.indices.push_back(index);
    begin = comma + 1;
  }
  choice.kind = choice.indices.size() == 1 ? EglDeviceChoice::Kind::kOne : EglDeviceChoice::Kind::kList;
  if (choice.kind == EglDeviceChoice::Kind::kOne) choice.indices.clear();
  return choice;
}

StatusOr<std::vector<BackendOptions>> WorkerBackendOptions(const BackendOptions& options,
                                                          size_t workers) {
  ASSIGN_OR_RETURN(EglDeviceChoice choice, ParseEglDeviceChoice(options.egl_device));
  std::vector<BackendOptions> out(workers, options);
  if (options.kind == BackendKind::kCpu || choice.kind == EglDeviceChoice::Kind::kOne) return out;
  StatusOr<std::vector<EglDeviceInfo>> listed = ListEglDevices();
  const bool auto_all = options.kind == BackendKind::kAuto && choice.kind == EglDeviceChoice::Kind::kAll;
  if (!listed.ok() && !auto_all) return listed.status();
  const std::vector<EglDeviceInfo> devices = listed.ok() ? listed.value() : std::vector<EglDeviceInfo>();
  std::vector<int> indices = choice.indices;
  if (choice.kind == EglDeviceChoice::Kind::kAll) {
    const bool any_nvidia = std::any_of(devices.begin(), devices.end(),
                                        [](const EglDeviceInfo& d) { return d.nvidia; });
    const bool any_hardware = std::any_of(devices.begin(), devices.end(),
                                          [](const EglDeviceInfo& d) { return !d.software; });
    for (const EglDeviceInfo& d : devices) {
      const bool take = any_nvidia ? d.nvidia : any_hardware ? !d.software : d.software;
      if (take) indices.push_back(d.index);
    }
    if (!any_hardware && options.kind == BackendKind::kAuto) {
      for (BackendOptions& o : out) o.kind = BackendKind::kCpu;  // as "auto" on software only
      return out;
    }
  }
  for (int index : indices)
    if (index >= int(devices.size()))
      return InvalidArgument("egl_device: device " + std::to_string(index) + " in '" +
                             options.egl_device + "' is out of range: EGL lists " +
                             std::to_string(devices.size()) + " device(s), 0 to " +
                             std::to_string(int(devices.size()) - 1));
  if (indices.empty()) return Unavailable("EGL: no device for egl_device 'all'");
  for (size_t i = 0; i < workers; ++i) out[i].egl_device = std::to_string(indices[i % indices.size()]);
  return out;
}

StatusOr<BackendKind> ParseBackendKind(const std::string& text) {
  if (text == "auto") return BackendKind::kAuto;
  if (text == "gl") return BackendKind::kGl;
  if (text == "cpu") return BackendKind::kCpu;
  return InvalidArgument("backend: expected auto, gl or cpu, got '" + text + "'");
}

}  // namespace voxel::gpu
