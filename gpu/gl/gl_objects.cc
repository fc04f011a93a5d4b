#include "gpu/gl/gl_objects.h"

#include <cstdio>
#include <vector>

namespace voxel::gpu {
namespace {

StatusOr<GLuint> Compile(GLenum type, const std::string& source) {
  const GLuint shader = glCreateShader(type);
  const char* text = source.c_str();
  glShaderSource(shader, 1, &text, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    GLint length = 0;
    glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
    std::vector<char> log(std::max(1, length));
    glGetShaderInfoLog(shader, length, nullptr, log.data());
    glDeleteShader(shader);
    return Internal(std::string("GL shader compile failed: ") + log.data());
  }
  return shader;
}

StatusOr<GlProgram> Link(const std::vector<GLuint>& shaders) {
  GlProgram program(glCreateProgram());
  for (GLuint s : shaders) glAttachShader(program.get(), s);
  glLinkProgram(program.get());
  for (GLuint s : shaders) glDeleteShader(s);
  GLint ok = 0;
  glGetProgramiv(program.get(), GL_LINK_STATUS, &ok);
  if (!ok) {
    GLint length = 0;
    glGetProgramiv(program.get(), GL_INFO_LOG_LENGTH, &length);
    std::vector<char> log(std::max(1, length));
    glGetProgramInfoLog(program.get(), length, nullptr, log.data());
    return Internal(std::string("GL program link failed: ") + log.data());
  }
  return program;
}

}  // namespace

StatusOr<GlProgram> LinkProgram(const std::string& vertex_source, const std::string& fragment_source) {
  ASSIGN_OR_RETURN(GLuint vs, Compile(GL_VERTEX_SHADER, vertex_source));
  StatusOr<GLuint> fs = Compile(GL_FRAGMENT_SHADER, fragment_source);
  if (!fs.ok()) {
    glDeleteShader(vs);
    return fs.status();
  }
  return Link({vs, fs.value()});
}

StatusOr<GlProgram> LinkComputeProgram(const std::string& compute_source) {
  ASSIGN_OR_RETURN(GLuint cs, Compile(GL_COMPUTE_SHADER, compute_source));
  return Link({cs});
}

Status GlErrorsStatus(const std::vector<GLenum>& errors, const char* what) {
  if (errors.empty()) return Status::Ok();
  bool device_lost = false;
  std::string names;
  for (const GLenum error : errors) {
    const char* name = error == GL_OUT_OF_MEMORY ? "GL_OUT_OF_MEMORY"
                       : error == GL_CONTEXT_LOST ? "GL_CONTEXT_LOST"
                       : error == GL_INVALID_OPERATION ? "GL_INVALID_OPERATION"
                       : error == GL_INVALID_VALUE ? "GL_INVALID_VALUE"
                       : error == GL_INVALID_ENUM ? "GL_INVALID_ENUM"
                       : error == GL_INVALID_FRAMEBUFFER_OPERATION ? "GL_INVALID_FRAMEBUFFER_OPERATION"
                       : "GL error";
    device_lost |= error == GL_OUT_OF_MEMORY || error == GL_CONTEXT_LOST;
    char code[48];
    std::snprintf(code, sizeof code, "%s (0x%04x)", name, error);
    names += (names.empty() ? "" : ", ") + std::string(code);
  }
  const std::string message = "GL: " + names + " during " + what;
  return device_lost ? Unavailable(message) : Internal(message);
}

Status CheckGlError(const char* what) {
  // GL records one error per kind until it is read; a lost context may report forever.
  std::vector<GLenum> errors;
  for (GLenum error = glGetError(); error != GL_NO_ERROR && errors.size() < 16; error = glGetError())
    errors.push_back(error);
  return GlErrorsStatus(errors, what);
}

}  // namespace voxel::gpu
