// The EGL device choice the GL tests use: VOXEL_TEST_EGL_DEVICE when set and not empty, else
// "auto" (hardware first, then Mesa's software device). scripts/gpu-check.sh sets "hardware"
// on a GPU host, so that a missing driver fails the tests instead of passing on llvmpipe, and
// "software" with --software. Tests only: the libraries take the choice as a value.
#pragma once

#include <cstdlib>
#include <string>

namespace voxel {

inline std::string TestEglDevice() {
  const char* choice = std::getenv("VOXEL_TEST_EGL_DEVICE");
  return choice != nullptr && *choice != '\0' ? choice : "auto";
}

}  // namespace voxel
