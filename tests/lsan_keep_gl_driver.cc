// ASan builds only (tests/CMakeLists.txt links this into every test executable): keeps Mesa's GL
// driver mapped until the process exits.
//
// eglTerminate dlcloses the driver (swrast_dri.so; libgallium-*.so in newer Mesa). Memory the
// driver still points to from its own globals then has no root left, and LeakSanitizer, which
// checks at exit, reports it as leaked (two 56-byte callocs made inside swrast_dri.so on the first
// draw with Mesa 22.3). Such a report cannot be suppressed by module: the library is gone when the
// report is symbolized, the driver has no frame pointers, and a slow unwind
// (fast_unwind_on_malloc=0) deadlocks in libgcc while llvmpipe registers its JIT frames. Marking
// the loaded driver RTLD_NODELETE keeps its globals scanned, so only memory that nothing points
// to is reported, and tests/lsan_mesa.supp can name the driver's frames.
//
// Before the first test, every EGL device not served by NVIDIA's driver is initialized once, each
// Mesa driver then loaded is pinned, and the display is terminated again. Test executables that
// do not link libEGL are left alone.
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <dlfcn.h>
#include <link.h>

#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace {

int CollectMesaDrivers(dl_phdr_info* info, size_t, void* out) {
  const char* name = info->dlpi_name;
  if (name != nullptr &&
      (std::strstr(name, "_dri.so") != nullptr || std::strstr(name, "libgallium") != nullptr)) {
    static_cast<std::vector<std::string>*>(out)->push_back(name);
  }
  return 0;
}

void PinLoadedMesaDrivers() {
  std::vector<std::string> drivers;
  dl_iterate_phdr(CollectMesaDrivers, &drivers);
  // RTLD_NOLOAD: only a driver that is already loaded. The handle is never closed, on purpose.
  for (const std::string& driver : drivers) {
    dlopen(driver.c_str(), RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
  }
}

template <typename F>
F EglProc(PFNEGLGETPROCADDRESSPROC get_proc, const char* name) {
  return reinterpret_cast<F>(get_proc(name));
}

class KeepGlDriverLoaded : public testing::Environment {
 public:
  void SetUp() override {
    void* egl = dlopen("libEGL.so.1", RTLD_NOW | RTLD_NOLOAD);
    if (egl == nullptr) return;  // this executable does not use EGL
    auto get_proc = reinterpret_cast<PFNEGLGETPROCADDRESSPROC>(dlsym(egl, "eglGetProcAddress"));
    if (get_proc == nullptr) return;
    auto query_devices = EglProc<PFNEGLQUERYDEVICESEXTPROC>(get_proc, "eglQueryDevicesEXT");
    auto device_string =
        EglProc<PFNEGLQUERYDEVICESTRINGEXTPROC>(get_proc, "eglQueryDeviceStringEXT");
    auto platform_display =
        EglProc<PFNEGLGETPLATFORMDISPLAYEXTPROC>(get_proc, "eglGetPlatformDisplayEXT");
    auto initialize = reinterpret_cast<PFNEGLINITIALIZEPROC>(dlsym(egl, "eglInitialize"));
    auto terminate = reinterpret_cast<PFNEGLTERMINATEPROC>(dlsym(egl, "eglTerminate"));
    if (!query_devices || !device_string || !platform_display || !initialize || !terminate) return;
    EGLDeviceEXT devices[16];
    EGLint count = 0;
    if (!query_devices(16, devices, &count)) return;
    for (EGLint i = 0; i < count; ++i) {
      const char* extensions = device_string(devices[i], EGL_EXTENSIONS);
      // NVIDIA's own driver, not Mesa: nothing to keep, and its initialization is slow.
      if (extensions != nullptr && std::strstr(extensions, "EGL_NV_device_cuda") != nullptr) {
        continue;
      }
      EGLDisplay display = platform_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
      if (display == EGL_NO_DISPLAY || !initialize(display, nullptr, nullptr)) continue;
      PinLoadedMesaDrivers();
      terminate(display);
    }
  }
};

[[maybe_unused]] testing::Environment* const kKeepGlDriverLoaded =
    testing::AddGlobalTestEnvironment(new KeepGlDriverLoaded);

}  // namespace
