#include "gpu/gl/egl_display.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <map>

namespace voxel::gpu {
namespace {

struct EglDeviceApi {
  PFNEGLQUERYDEVICESEXTPROC query_devices = nullptr;
  PFNEGLQUERYDEVICESTRINGEXTPROC query_device_string = nullptr;
  PFNEGLGETPLATFORMDISPLAYEXTPROC get_platform_display = nullptr;
  bool ok() const { return query_devices && query_device_string && get_platform_display; }
};

const EglDeviceApi& DeviceApi() {
  static const EglDeviceApi api = [] {
    EglDeviceApi a;
    a.query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
    a.query_device_string =
        reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(eglGetProcAddress("eglQueryDeviceStringEXT"));
    a.get_platform_display =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
    return a;
  }();
  return api;
}

StatusOr<std::vector<EGLDeviceEXT>> QueryDevices() {
  const EglDeviceApi& api = DeviceApi();
  if (!api.ok()) return Unavailable("EGL: no EGL_EXT_device_enumeration / platform_device support");
  EGLint count = 0;
  if (!api.query_devices(0, nullptr, &count) || count <= 0)
    return Unavailable("EGL: eglQueryDevicesEXT found no device (" + EglErrorString(eglGetError()) + ")");
  std::vector<EGLDeviceEXT> devices(count);
  api.query_devices(count, devices.data(), &count);
  devices.resize(count);
  return devices;
}

// Hardware first (NVIDIA ahead of other vendors), software last.
int Rank(const EglDeviceInfo& d) {
  if (d.software) return 2;
  return d.extensions.find("EGL_NV_device_cuda") != std::string::npos ? 0 : 1;
}

}  // namespace

std::string EglErrorString(EGLint error) {
  const char* name = "EGL_UNKNOWN";
  switch (error) {
    case EGL_SUCCESS: name = "EGL_SUCCESS"; break;
    case EGL_NOT_INITIALIZED: name = "EGL_NOT_INITIALIZED"; break;
    case EGL_BAD_ACCESS: name = "EGL_BAD_ACCESS"; break;
    case EGL_BAD_ALLOC: name = "EGL_BAD_ALLOC"; break;
    case EGL_BAD_ATTRIBUTE: name = "EGL_BAD_ATTRIBUTE"; break;
    case EGL_BAD_CONFIG: name = "EGL_BAD_CONFIG"; break;
    case EGL_BAD_CONTEXT: name = "EGL_BAD_CONTEXT"; break;
    case EGL_BAD_DISPLAY: name = "EGL_BAD_DISPLAY"; break;
    case EGL_BAD_MATCH: name = "EGL_BAD_MATCH"; break;
    case EGL_BAD_PARAMETER: name = "EGL_BAD_PARAMETER"; break;
    case EGL_BAD_SURFACE: name = "EGL_BAD_SURFACE"; break;
    case EGL_CONTEXT_LOST: name = "EGL_CONTEXT_LOST"; break;
    default: break;
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s (0x%04x)", name, unsigned(error));
  return buf;
}

StatusOr<std::vector<EglDeviceInfo>> ListEglDevices() {
  ASSIGN_OR_RETURN(std::vector<EGLDeviceEXT> devices, QueryDevices());
  std::vector<EglDeviceInfo> out;
  for (size_t i = 0; i < devices.size(); ++i) {
    EglDeviceInfo info;
    info.index = int(i);
    const char* ext = DeviceApi().query_device_string(devices[i], EGL_EXTENSIONS);
    info.extensions = ext ? ext : "";
    info.software = info.extensions.find("EGL_MESA_device_software") != std::string::npos;
    out.push_back(info);
  }
  return out;
}

StatusOr<std::unique_ptr<EglDisplay>> EglDisplay::Open(const std::string& choice) {
  ASSIGN_OR_RETURN(std::vector<EGLDeviceEXT> devices, QueryDevices());
  ASSIGN_OR_RETURN(std::vector<EglDeviceInfo> infos, ListEglDevices());
  std::vector<EglDeviceInfo> candidates;
  if (choice == "auto" || choice == "hardware" || choice == "software") {
    for (const EglDeviceInfo& d : infos)
      if (choice == "auto" || d.software == (choice == "software")) candidates.push_back(d);
    std::stable_sort(candidates.begin(), candidates.end(),
                     [](const EglDeviceInfo& a, const EglDeviceInfo& b) { return Rank(a) < Rank(b); });
  } else {
    char* end = nullptr;
    const long index = std::strtol(choice.c_str(), &end, 10);
    if (choice.empty() || *end != '\0' || index < 0 || index >= long(infos.size()))
      return InvalidArgument("egl_device: expected auto, hardware, software or an index below " +
                             std::to_string(infos.size()) + ", got '" + choice + "'");
    candidates.push_back(infos[index]);
  }
  std::string failures;
  for (EglDeviceInfo& d : candidates) {
    EGLDisplay display =
        DeviceApi().get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[d.index], nullptr);
    EGLint major = 0, minor = 0;
    if (display == EGL_NO_DISPLAY || !eglInitialize(display, &major, &minor)) {
      failures += " device " + std::to_string(d.index) + ": " + EglErrorString(eglGetError()) + ";";
      continue;
    }
    const char* vendor = eglQueryString(display, EGL_VENDOR);
    d.vendor = vendor ? vendor : "";
    return std::unique_ptr<EglDisplay>(new EglDisplay(display, d));
  }
  return Unavailable("EGL: no usable device for '" + choice + "':" +
                     (failures.empty() ? std::string(" none matched") : failures));
}

StatusOr<std::shared_ptr<EglDisplay>> EglDisplay::Shared(const std::string& choice) {
  static std::mutex mutex;
  static std::map<std::string, std::weak_ptr<EglDisplay>> displays;
  std::lock_guard<std::mutex> lock(mutex);
  if (std::shared_ptr<EglDisplay> live = displays[choice].lock()) return live;
  ASSIGN_OR_RETURN(std::unique_ptr<EglDisplay> opened, Open(choice));
  std::shared_ptr<EglDisplay> shared(std::move(opened));
  displays[choice] = shared;
  return shared;
}

EglDisplay::~EglDisplay() { eglTerminate(display_); }

}  // namespace voxel::gpu
