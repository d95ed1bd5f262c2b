#include "fusion/gl/GlProgram.h"

#include <initializer_list>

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

Expected<GlName> Link(std::initializer_list<const GlName*> shaders) {
  GLuint p = glCreateProgram();
  GlName program(p, [](GLuint x) { glDeleteProgram(x); });
  for (const GlName* s : shaders) glAttachShader(p, s->get());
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

}  // namespace

Expected<GlName> LinkProgram(const std::string& vertex, const std::string& fragment) {
  auto vs = Compile(GL_VERTEX_SHADER, vertex);
  if (!vs) return vs.error();
  auto fs = Compile(GL_FRAGMENT_SHADER, fragment);
  if (!fs) return fs.error();
  return Link({&*vs, &*fs});
}

Expected<GlName> LinkComputeProgram(const std::string& compute) {
  auto cs = Compile(GL_COMPUTE_SHADER, compute);
  if (!cs) return cs.error();
  return Link({&*cs});
}

}  // namespace tessera::gl
