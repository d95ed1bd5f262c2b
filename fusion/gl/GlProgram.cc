#include "fusion/gl/GlProgram.h"

namespace tessera::gl {
namespace {

Expected<GlName> Compile(GLenum type, const std::string& source) {
  GLuint s = glCreateShader(type);
  GlName name(s, [](GLuint x) { glDeleteShader(x); });
  const char* src = source.c_str();
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[4096] = {0};
    glGetShaderInfoLog(s, sizeof log - 1, nullptr, log);
    return MakeError(ErrorKind::kEnvironment, std::string("shader does not compile: ") + log);
  }
  return name;
}

}  // namespace

Expected<GlName> LinkProgram(const std::string& vertex, const std::string& fragment) {
  auto vs = Compile(GL_VERTEX_SHADER, vertex);
  if (!vs) return vs.error();
  auto fs = Compile(GL_FRAGMENT_SHADER, fragment);
  if (!fs) return fs.error();
  GLuint p = glCreateProgram();
  GlName program(p, [](GLuint x) { glDeleteProgram(x); });
  glAttachShader(p, vs->get());
  glAttachShader(p, fs->get());
  glLinkProgram(p);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[4096] = {0};
    glGetProgramInfoLog(p, sizeof log - 1, nullptr, log);
    return MakeError(ErrorKind::kEnvironment, std::string("shader program does not link: ") + log);
  }
  return program;
}

}  // namespace tessera::gl
