#include "gpu/gl/egl_context.h"

#define GL_GLEXT_PROTOTYPES
#include <GL/glcorearb.h>

namespace voxel::gpu {

StatusOr<std::unique_ptr<EglContext>> EglContext::Create(std::shared_ptr<EglDisplay> display) {
  if (!eglBindAPI(EGL_OPENGL_API))
    return Unavailable("EGL: eglBindAPI(OpenGL) failed: " + EglErrorString(eglGetError()));
  const EGLint attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 4,
                               EGL_CONTEXT_MINOR_VERSION, 5,
                               EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                               EGL_NONE};
  EGLContext context =
      eglCreateContext(display->handle(), EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attributes);
  if (context == EGL_NO_CONTEXT)
    return Unavailable("EGL: eglCreateContext(OpenGL 4.5 core) failed: " +
                       EglErrorString(eglGetError()));
  std::unique_ptr<EglContext> owned(new EglContext(std::move(display), context));
  if (!eglMakeCurrent(owned->display_->handle(), EGL_NO_SURFACE, EGL_NO_SURFACE, context))
    return Unavailable("EGL: eglMakeCurrent(surfaceless) failed: " + EglErrorString(eglGetError()));
  const char* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  owned->renderer_ = renderer ? renderer : "unknown";
  return owned;
}

EglContext::~EglContext() {
  if (eglGetCurrentContext() == context_)
    eglMakeCurrent(display_->handle(), EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(display_->handle(), context_);
}

}  // namespace voxel::gpu
