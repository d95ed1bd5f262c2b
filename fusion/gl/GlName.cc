#include "fusion/gl/GlName.h"

#include <cstdio>
#include <string>

namespace tessera::gl {

GlName MakeTexture() {
  GLuint n = 0;
  glGenTextures(1, &n);
  return GlName(n, [](GLuint x) { glDeleteTextures(1, &x); });
}

GlName MakeFramebuffer() {
  GLuint n = 0;
  glGenFramebuffers(1, &n);
  return GlName(n, [](GLuint x) { glDeleteFramebuffers(1, &x); });
}

GlName MakeVertexArray() {
  GLuint n = 0;
  glGenVertexArrays(1, &n);
  return GlName(n, [](GLuint x) { glDeleteVertexArrays(1, &x); });
}

GlName MakeBuffer() {
  GLuint n = 0;
  glGenBuffers(1, &n);
  return GlName(n, [](GLuint x) { glDeleteBuffers(1, &x); });
}

Status GlCheck(const char* what) {
  const GLenum e = glGetError();
  if (e == GL_NO_ERROR) return OkStatus();
  char buf[32];
  std::snprintf(buf, sizeof buf, " (GL error 0x%04X)", static_cast<unsigned>(e));
  while (glGetError() != GL_NO_ERROR) {
  }
  return MakeError(ErrorKind::kEnvironment, std::string(what) + buf);
}

}  // namespace tessera::gl
