#pragma once
// A headless OpenGL context through EGL: no X server, no window, rendering into
// framebuffer objects only (docs/gpu.md).
//
// Device choice: eglQueryDevicesEXT lists the EGL devices; a device whose own
// extension string has EGL_MESA_device_software is Mesa's software renderer
// (llvmpipe), every other one is hardware (NVIDIA, AMD, Intel through their EGL
// drivers). On a machine with a GPU the list holds both, so the choice is explicit:
// hardware first, then software, then EGL_PLATFORM_SURFACELESS_MESA as the last
// resort. The context is desktop OpenGL, core profile, at least 3.3.
//
// Threads: a context is current on at most one thread at a time. Create() makes it
// current on the calling thread; makeCurrent() moves it to another one (after the
// first thread released it with releaseCurrent()).
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/Expected.h"

namespace tessera {

enum class EglDevicePreference {
  kHardwareFirst,  // a GPU if any, else Mesa's software device, else the surfaceless platform
  kSoftwareOnly,   // Mesa's software device (or the surfaceless platform): reproducible CI numbers
};

struct EglContextOptions {
  EglDevicePreference device = EglDevicePreference::kHardwareFirst;
  int gl_major = 3;  // the lowest desktop GL core version accepted
  int gl_minor = 3;
  Status validate() const;
};

// What Create() found, for logs and for tests that must know the renderer.
struct EglDeviceInfo {
  std::string platform;    // "device" or "surfaceless"
  int device_index = -1;   // in eglQueryDevicesEXT order; -1 for the surfaceless platform
  bool software = false;   // Mesa's software device (llvmpipe)
  std::string egl_vendor;  // EGL_VENDOR
  std::string gl_vendor, gl_renderer, gl_version;
};

class EglContext {
 public:
  // Every failure is ErrorKind::kEnvironment, naming each device tried and the EGL
  // error code it gave.
  static Expected<std::unique_ptr<EglContext>> Create(const EglContextOptions& options = {});
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  // Makes this context current on the calling thread (a no-op when it already is).
  Status makeCurrent();
  // Releases it from the calling thread, so another thread can make it current.
  Status releaseCurrent();

  const EglDeviceInfo& info() const { return info_; }
  // One line: platform, device, software or hardware, GL_RENDERER, GL_VERSION.
  std::string description() const;
  // GL extensions of the context (glGetStringi).
  bool hasGlExtension(std::string_view name) const;

 private:
  EglContext() = default;
  void* display_ = nullptr;  // EGLDisplay
  void* context_ = nullptr;  // EGLContext
  EglDeviceInfo info_;
  std::vector<std::string> gl_extensions_;
};

}  // namespace tessera
