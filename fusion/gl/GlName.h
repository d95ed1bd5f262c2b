#pragma once
// One GL name and how to delete it (RAII for every GL entity), the constructors of the
// kinds the warp uses, and the GL error check. Needs a current context throughout.
#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/glcorearb.h>

#include <utility>

#include "core/Expected.h"

namespace tessera::gl {

class GlName {
 public:
  using Delete = void (*)(GLuint);
  GlName() = default;
  GlName(GLuint name, Delete del) : name_(name), del_(del) {}
  GlName(GlName&& o) noexcept : name_(std::exchange(o.name_, 0)), del_(o.del_) {}
  GlName& operator=(GlName&& o) noexcept {
    if (this != &o) {
      reset();
      name_ = std::exchange(o.name_, 0);
      del_ = o.del_;
    }
    return *this;
  }
  GlName(const GlName&) = delete;
  GlName& operator=(const GlName&) = delete;
  ~GlName() { reset(); }
  void reset() {
    if (name_ != 0 && del_ != nullptr) del_(name_);
    name_ = 0;
  }
  GLuint get() const { return name_; }

 private:
  GLuint name_ = 0;
  Delete del_ = nullptr;
};

GlName MakeTexture();
GlName MakeFramebuffer();
GlName MakeVertexArray();
GlName MakeBuffer();

// OK, or kEnvironment naming `what` and the GL error (all pending errors are cleared).
Status GlCheck(const char* what);

}  // namespace tessera::gl
