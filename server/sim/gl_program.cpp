#include "server/sim/gl_program.h"

#include <cmath>
#include <cstdio>

#include "common/check.h"

namespace onav::sim::gl {

namespace {

GLuint compile(GLenum type, const std::string& source, const char* who, const char* what) {
  const GLuint shader = glCreateShader(type);
  const char* text = source.c_str();
  glShaderSource(shader, 1, &text, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    char log[2048] = {};
    glGetShaderInfoLog(shader, sizeof log, nullptr, log);
    glDeleteShader(shader);
    throw Error(std::string(who) + ": compiling the " + what + " shader failed: " + log);
  }
  return shader;
}

}  // namespace

void check(const char* who, const char* what) {
  const GLenum error = glGetError();
  if (error == GL_NO_ERROR) return;
  char hex[16];
  std::snprintf(hex, sizeof hex, "0x%04X", static_cast<unsigned>(error));
  throw Error(std::string(who) + ": GL error " + hex + " " + what);
}

GLuint link_program(const std::string& vertex, const std::string& fragment, const char* who, const char* what) {
  const GLuint vs = compile(GL_VERTEX_SHADER, vertex, who, what);
  GLuint fs = 0;
  try {
    fs = compile(GL_FRAGMENT_SHADER, fragment, who, what);
  } catch (...) {
    glDeleteShader(vs);
    throw;
  }
  const GLuint program = glCreateProgram();
  glAttachShader(program, vs);
  glAttachShader(program, fs);
  glLinkProgram(program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = GL_FALSE;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    char log[2048] = {};
    glGetProgramInfoLog(program, sizeof log, nullptr, log);
    glDeleteProgram(program);
    throw Error(std::string(who) + ": linking the " + what + " program failed: " + log);
  }
  return program;
}

Eigen::Matrix4f projection(const CameraSpec& c) {
  const float tx = std::tan(c.hfov / 2);
  const float ty = tx * static_cast<float>(c.height) / static_cast<float>(c.width);
  const float n = c.near_plane, f = c.far_plane;
  Eigen::Matrix4f p = Eigen::Matrix4f::Zero();
  p(0, 0) = 1 / tx;
  p(1, 1) = -1 / ty;
  p(2, 2) = (f + n) / (n - f);
  p(2, 3) = 2 * f * n / (n - f);
  p(3, 2) = -1;
  return p;
}

}  // namespace onav::sim::gl
