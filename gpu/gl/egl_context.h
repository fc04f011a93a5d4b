// A surfaceless OpenGL 4.5 core context, current on the thread that created it for its whole
// life (a GL context belongs to one worker thread). Destruction makes it non-current first.
#pragma once

#include <memory>
#include <string>

#include "gpu/gl/egl_display.h"

namespace voxel::gpu {

class EglContext {
 public:
  // Creates the context on `display` and makes it current on the calling thread.
  // UNAVAILABLE with the decoded EGL error on failure.
  static StatusOr<std::unique_ptr<EglContext>> Create(std::shared_ptr<EglDisplay> display);
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  const EglDisplay& display() const { return *display_; }
  std::string renderer() const { return renderer_; }  // GL_RENDERER, e.g. "llvmpipe (LLVM ...)"

 private:
  EglContext(std::shared_ptr<EglDisplay> display, EGLContext context)
      : display_(std::move(display)), context_(context) {}
  std::shared_ptr<EglDisplay> display_;
  EGLContext context_;
  std::string renderer_;
};

}  // namespace voxel::gpu
