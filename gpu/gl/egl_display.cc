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
  return d.nvidia ? 0 : 1;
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
    info.nvidia = info.extensions.find("EGL_NV_device_cuda") != std::string::npos;
    out.push_back(info);
  }
  return out;
}

namespace {

// The devices `choice` names, in the order Open and Shared try them.
StatusOr<std::vector<EglDeviceInfo>> Candidates(const std::string& choice) {
  ASSIGN_OR_RETURN(std::vector<EglDeviceInfo> infos, ListEglDevices());
  std::vector<EglDeviceInfo> candidates;
  if (choice == "auto" || choice == "hardware" || choice == "software") {
    for (const EglDeviceInfo& d : infos)
      if (choice == "auto" || d.software == (choice == "software")) candidates.push_back(d);
    std::stable_sort(candidates.begin(), candidates.end(),
                     [](const EglDeviceInfo& a, const EglDeviceInfo& b) { return Rank(a) < Rank(b); });
    return candidates;
  }
  char* end = nullptr;
  const long index = std::strtol(choice.c_str(), &end, 10);
  if (choice.empty() || *end != '\0' || index < 0 || index >= long(infos.size()))
    return InvalidArgument("egl_device: expected auto, hardware, software or an index below " +
                           std::to_string(infos.size()) + ", got '" + choice + "'");
  candidates.push_back(infos[index]);
  return candidates;
}

// `failures`: " EGL: device 0: EGL_BAD_...;" per candidate that did not initialize.
Status NoUsableDevice(const std::string& choice, const std::string& failures) {
  return Unavailable("EGL: no usable device for '" + choice + "':" +
                     (failures.empty() ? std::string(" none matched") : failures));
}

}  // namespace

StatusOr<std::unique_ptr<EglDisplay>> EglDisplay::Initialize(EGLDeviceEXT device, EglDeviceInfo info) {
  EGLDisplay display = DeviceApi().get_platform_display(EGL_PLATFORM_DEVICE_EXT, device, nullptr);
  EGLint major = 0, minor = 0;
  if (display == EGL_NO_DISPLAY || !eglInitialize(display, &major, &minor))
    return Unavailable("EGL: device " + std::to_string(info.index) + ": " + EglErrorString(eglGetError()));
  const char* vendor = eglQueryString(display, EGL_VENDOR);
  info.vendor = vendor ? vendor : "";
  return std::unique_ptr<EglDisplay>(new EglDisplay(display, std::move(info)));
}

StatusOr<std::unique_ptr<EglDisplay>> EglDisplay::Open(const std::string& choice) {
  ASSIGN_OR_RETURN(std::vector<EGLDeviceEXT> devices, QueryDevices());
  ASSIGN_OR_RETURN(std::vector<EglDeviceInfo> candidates, Candidates(choice));
  std::string failures;
  for (EglDeviceInfo& d : candidates) {
    StatusOr<std::unique_ptr<EglDisplay>> opened = Initialize(devices[d.index], d);
    if (opened.ok()) return opened;
    failures += " " + opened.status().message() + ";";
  }
  return NoUsableDevice(choice, failures);
}

StatusOr<std::shared_ptr<EglDisplay>> EglDisplay::Shared(const std::string& choice) {
  // By device, not by choice: two choices naming one device must not initialize (and later
  // terminate) its display twice. Never destroyed: a display released during exit still locks.
  static std::mutex& mutex = *new std::mutex;
  static auto& displays = *new std::map<EGLDeviceEXT, std::weak_ptr<EglDisplay>>;
  ASSIGN_OR_RETURN(std::vector<EGLDeviceEXT> devices, QueryDevices());
  ASSIGN_OR_RETURN(std::vector<EglDeviceInfo> candidates, Candidates(choice));
  std::lock_guard<std::mutex> lock(mutex);
  std::string failures;
  for (EglDeviceInfo& d : candidates) {
    const EGLDeviceEXT device = devices[d.index];
    if (std::shared_ptr<EglDisplay> live = displays[device].lock()) return live;
    StatusOr<std::unique_ptr<EglDisplay>> opened = Initialize(device, d);
    if (!opened.ok()) {
      failures += " " + opened.status().message() + ";";
      continue;
    }
    // The last owner's release races a new Shared() for the device: its weak_ptr has expired
    // before this deleter runs, so the new caller may have initialized the same EGLDisplay
    // handle again meanwhile. Then the new object owns the handle and this one must not end it.
    std::shared_ptr<EglDisplay> shared(opened.value().release(), [device](EglDisplay* display) {
      std::lock_guard<std::mutex> release_lock(mutex);
      if (!displays[device].expired()) display->display_ = EGL_NO_DISPLAY;
      delete display;
    });
    displays[device] = shared;
    return shared;
  }
  return NoUsableDevice(choice, failures);
}

EglDisplay::~EglDisplay() {
  if (display_ != EGL_NO_DISPLAY) eglTerminate(display_);
}

}  // namespace voxel::gpu
