// Move-only owners of GL object names. They must be destroyed on the thread whose context
// created them, before that context (the backend that owns them declares them after the
// context, so they go first).
#pragma once

#define GL_GLEXT_PROTOTYPES
#include <GL/glcorearb.h>

#include <string>
#include <utility>
#include <vector>

#include "common/status.h"

namespace voxel::gpu {

template <void (*Delete)(GLuint)>
class GlName {
 public:
  GlName() = default;
  explicit GlName(GLuint name) : name_(name) {}
  ~GlName() { if (name_) Delete(name_); }
  GlName(GlName&& other) noexcept : name_(std::exchange(other.name_, 0)) {}
  GlName& operator=(GlName&& other) noexcept {
    if (this != &other) {
      if (name_) Delete(name_);
      name_ = std::exchange(other.name_, 0);
    }
    return *this;
  }
  GLuint get() const { return name_; }

 private:
  GLuint name_ = 0;
};

inline void DeleteBuffer(GLuint n) { glDeleteBuffers(1, &n); }
inline void DeleteTexture(GLuint n) { glDeleteTextures(1, &n); }
inline void DeleteFramebuffer(GLuint n) { glDeleteFramebuffers(1, &n); }
inline void DeleteVertexArray(GLuint n) { glDeleteVertexArrays(1, &n); }
inline void DeleteProgram(GLuint n) { glDeleteProgram(n); }

using GlBuffer = GlName<DeleteBuffer>;
using GlTexture = GlName<DeleteTexture>;
using GlFramebuffer = GlName<DeleteFramebuffer>;
using GlVertexArray = GlName<DeleteVertexArray>;
using GlProgram = GlName<DeleteProgram>;

inline GlBuffer MakeBuffer() { GLuint n = 0; glCreateBuffers(1, &n); return GlBuffer(n); }
inline GlTexture MakeTexture2D() { GLuint n = 0; glCreateTextures(GL_TEXTURE_2D, 1, &n); return GlTexture(n); }
inline GlFramebuffer MakeFramebuffer() { GLuint n = 0; glCreateFramebuffers(1, &n); return GlFramebuffer(n); }
inline GlVertexArray MakeVertexArray() { GLuint n = 0; glCreateVertexArrays(1, &n); return GlVertexArray(n); }

// Compiles and links; INTERNAL with the info log on failure (our shaders are fixed, so a
// failure is a driver problem or a bug).
StatusOr<GlProgram> LinkProgram(const std::string& vertex_source, const std::string& fragment_source);
StatusOr<GlProgram> LinkComputeProgram(const std::string& compute_source);

// Takes every pending GL error (so that none is left for the next check) and returns OK, or
// the status GlErrorsStatus gives for them.
Status CheckGlError(const char* what);

// What GL errors mean for the job, naming them all and `what`: UNAVAILABLE when one is
// GL_OUT_OF_MEMORY or a lost context (the worker rebuilds its context; a retry can succeed),
// INTERNAL otherwise (GL_INVALID_*: a bug of ours, which no retry fixes). OK for none.
Status GlErrorsStatus(const std::vector<GLenum>& errors, const char* what);

}  // namespace voxel::gpu
