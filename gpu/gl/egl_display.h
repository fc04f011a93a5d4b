// An initialized EGL display on one enumerated device (EGL_EXT_device_enumeration), no window
// system. The owner terminates it; contexts made on it must be destroyed first.
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include "common/status.h"

namespace voxel::gpu {

struct EglDeviceInfo {
  int index = 0;
  std::string vendor;      // EGL_VENDOR of the device's display, or "" before init
  std::string extensions;  // device extensions
  bool software = false;   // EGL_MESA_device_software (llvmpipe)
  bool nvidia = false;     // EGL_NV_device_cuda (an NVIDIA GPU)
};

// Devices as eglQueryDevicesEXT lists them; UNAVAILABLE when EGL has no device enumeration.
StatusOr<std::vector<EglDeviceInfo>> ListEglDevices();

class EglDisplay {
 public:
  // `choice`: "auto" (hardware devices first, NVIDIA before others, then software),
  // "hardware", "software", or a device index. Tries candidates in order until one
  // initializes; UNAVAILABLE naming each failure otherwise, INVALID_ARGUMENT for an unknown
  // choice or an index out of range. The display terminates when this object dies, which also
  // ends every context on the same device: use Shared() unless this is the only display of the
  // process.
  static StatusOr<std::unique_ptr<EglDisplay>> Open(const std::string& choice);
  // One display per device for the whole process, whichever choice names it ("auto",
  // "software" and the software device's index share one object): EGL returns the same handle
  // for a device, and eglTerminate is not reference counted, so every context of a process
  // shares it. A candidate that already has a live display is taken before later ones.
  static StatusOr<std::shared_ptr<EglDisplay>> Shared(const std::string& choice);
  ~EglDisplay();
  EglDisplay(const EglDisplay&) = delete;
  EglDisplay& operator=(const EglDisplay&) = delete;

  EGLDisplay handle() const { return display_; }
  const EglDeviceInfo& device() const { return device_; }

 private:
  EglDisplay(EGLDisplay display, EglDeviceInfo device) : display_(display), device_(std::move(device)) {}
  // Initializes `device`'s display; UNAVAILABLE with the EGL error.
  static StatusOr<std::unique_ptr<EglDisplay>> Initialize(EGLDeviceEXT device, EglDeviceInfo info);
  EGLDisplay display_;
  EglDeviceInfo device_;
};

// "EGL_BAD_ALLOC (0x3003)" style text for eglGetError() values.
std::string EglErrorString(EGLint error);

}  // namespace voxel::gpu
