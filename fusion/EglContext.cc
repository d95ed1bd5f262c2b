#include "fusion/EglContext.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>

#include <dlfcn.h>
#include <link.h>

#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace tessera {
namespace {

std::string Hex(EGLint code) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%04X", static_cast<unsigned>(code));
  return buf;
}

const char* EglErrorName(EGLint code) {
  switch (code) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
    case EGL_CONTEXT_LOST: return "EGL_CONTEXT_LOST";
    default: return "EGL error";
  }
}

// "what failed: EGL_BAD_MATCH (0x3009)", with the error of the last EGL call.
std::string EglFailure(const std::string& what) {
  const EGLint code = eglGetError();
  return what + ": " + EglErrorName(code) + " (" + Hex(code) + ")";
}

bool HasWord(const char* list, std::string_view word) {
  if (list == nullptr) return false;
  const std::string_view s(list);
  for (size_t pos = 0; (pos = s.find(word, pos)) != std::string_view::npos; pos += word.size()) {
    const bool starts = pos == 0 || s[pos - 1] == ' ';
    const bool ends = pos + word.size() == s.size() || s[pos + word.size()] == ' ';
    if (starts && ends) return true;
  }
  return false;
}

// EGL displays are per device and process-wide: eglTerminate on one would pull the
// display from under every other context on it. Count our users of each display.
std::mutex g_display_mutex;
std::map<EGLDisplay, int> g_display_users;

// Mesa's eglTerminate unloads its driver modules (dlclose), and the next context loads
// them again; their data still pointed at a few blocks Mesa allocated, which LeakSanitizer
// then reports from "<unknown module>" at exit (under `tessera fusion --backend gl` as in
// the tests). Pinned after the first initialise (RTLD_NODELETE, the handle never closed),
// they stay loaded until the process exits; eglTerminate still ends the display and its
// threads. Other vendors' modules are left alone.
void PinMesaDriverModules() {
  std::vector<std::string> modules;
  dl_iterate_phdr(
      [](dl_phdr_info* info, size_t, void* out) {
        const std::string name = info->dlpi_name != nullptr ? info->dlpi_name : "";
        if (name.find("_dri.so") != std::string::npos || name.find("libgallium") != std::string::npos ||
            name.find("libEGL_mesa") != std::string::npos || name.find("libglapi") != std::string::npos)
          static_cast<std::vector<std::string>*>(out)->push_back(name);
        return 0;
      },
      &modules);
  for (const std::string& name : modules) (void)dlopen(name.c_str(), RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
}

bool AcquireDisplay(EGLDisplay display) {
  std::lock_guard<std::mutex> lock(g_display_mutex);
  int& users = g_display_users[display];
  if (users == 0) {
    EGLint major = 0, minor = 0;
    if (!eglInitialize(display, &major, &minor)) {
      g_display_users.erase(display);
      return false;
    }
    PinMesaDriverModules();
  }
  ++users;
  return true;
}

void ReleaseDisplay(EGLDisplay display) {
  std::lock_guard<std::mutex> lock(g_display_mutex);
  auto it = g_display_users.find(display);
  if (it == g_display_users.end()) return;
  if (--it->second == 0) {
    eglTerminate(display);
    g_display_users.erase(it);
  }
}

std::string GlString(GLenum name) {
  const GLubyte* s = glGetString(name);
  return s != nullptr ? reinterpret_cast<const char*>(s) : std::string();
}

bool LooksSoftware(const std::string& renderer) {
  return renderer.find("llvmpipe") != std::string::npos || renderer.find("softpipe") != std::string::npos ||
         renderer.find("swrast") != std::string::npos;
}

}  // namespace

Status EglContextOptions::validate() const {
  if (gl_major < 3 || gl_major > 4 || gl_minor < 0 || gl_minor > 6 || (gl_major == 3 && gl_minor < 3))
    return MakeError(ErrorKind::kInvalidArgument, "gl version must be a core profile version from 3.3 to 4.6");
  return OkStatus();
}

Expected<std::unique_ptr<EglContext>> EglContext::Create(const EglContextOptions& options) {
  if (auto s = options.validate(); !s) return s.error();
  auto get_platform_display =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_platform_display == nullptr)
    return MakeError(ErrorKind::kEnvironment, "EGL has no eglGetPlatformDisplayEXT (EGL_EXT_platform_base)");
  const char* client_extensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);

  std::vector<std::string> tried;
  std::unique_ptr<EglContext> ctx(new EglContext());

  // Initialises `display`, creates a core context on it and makes it current.
  auto try_display = [&](EGLDisplay display, const std::string& what) -> bool {
    if (display == EGL_NO_DISPLAY) {
      tried.push_back(EglFailure(what + ": eglGetPlatformDisplayEXT"));
      return false;
    }
    if (!AcquireDisplay(display)) {
      tried.push_back(EglFailure(what + ": eglInitialize"));
      return false;
    }
    auto fail = [&](const std::string& step) {
      tried.push_back(EglFailure(what + ": " + step));
      ReleaseDisplay(display);
      return false;
    };
    if (!eglBindAPI(EGL_OPENGL_API)) return fail("eglBindAPI(EGL_OPENGL_API)");
    const char* display_extensions = eglQueryString(display, EGL_EXTENSIONS);
    if (!HasWord(display_extensions, "EGL_KHR_surfaceless_context"))
      return fail("no EGL_KHR_surfaceless_context");
    const EGLint config_attribs[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLConfig config = nullptr;
    EGLint configs = 0;
    if (!eglChooseConfig(display, config_attribs, &config, 1, &configs) || configs < 1) {
      if (!HasWord(display_extensions, "EGL_KHR_no_config_context")) return fail("eglChooseConfig (no GL config)");
      config = nullptr;  // EGL_NO_CONFIG_KHR
    }
    const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                                      options.gl_major,
                                      EGL_CONTEXT_MINOR_VERSION,
                                      options.gl_minor,
                                      EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                      EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                      EGL_NONE};
    EGLContext context = eglCreateContext(display, config, EGL_NO_CONTEXT, context_attribs);
    if (context == EGL_NO_CONTEXT) return fail("eglCreateContext (GL " + std::to_string(options.gl_major) + "." +
                                               std::to_string(options.gl_minor) + " core)");
    if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context)) {
      const std::string message = EglFailure(what + ": eglMakeCurrent");
      eglDestroyContext(display, context);
      ReleaseDisplay(display);
      tried.push_back(message);
      return false;
    }
    ctx->display_ = display;
    ctx->context_ = context;
    const char* vendor = eglQueryString(display, EGL_VENDOR);
    ctx->info_.egl_vendor = vendor != nullptr ? vendor : "";
    ctx->info_.gl_vendor = GlString(GL_VENDOR);
    ctx->info_.gl_renderer = GlString(GL_RENDERER);
    ctx->info_.gl_version = GlString(GL_VERSION);
    GLint n = 0;
    glGetIntegerv(GL_NUM_EXTENSIONS, &n);
    ctx->gl_extensions_.clear();
    for (GLint i = 0; i < n; ++i) {
      const GLubyte* e = glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i));
      if (e != nullptr) ctx->gl_extensions_.emplace_back(reinterpret_cast<const char*>(e));
    }
    return true;
  };

  // 1. Devices, hardware before software (or software only).
  auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  auto query_device_string =
      reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(eglGetProcAddress("eglQueryDeviceStringEXT"));
  if (query_devices != nullptr && query_device_string != nullptr &&
      HasWord(client_extensions, "EGL_EXT_platform_device")) {
    EGLint count = 0;
    std::vector<EGLDeviceEXT> devices;
    if (query_devices(0, nullptr, &count) && count > 0) {
      devices.resize(static_cast<size_t>(count));
      if (!query_devices(count, devices.data(), &count)) {
        tried.push_back(EglFailure("eglQueryDevicesEXT"));
        count = 0;
      }
      devices.resize(static_cast<size_t>(count));
    } else {
      tried.push_back(count == 0 ? std::string("eglQueryDevicesEXT: no device") : EglFailure("eglQueryDevicesEXT"));
    }
    std::vector<std::pair<int, bool>> order;  // (index, software)
    for (int pass = 0; pass < 2; ++pass) {
      const bool want_software = pass == 1;
      if (!want_software && options.device == EglDevicePreference::kSoftwareOnly) continue;
      for (int i = 0; i < static_cast<int>(devices.size()); ++i) {
        const bool software = HasWord(query_device_string(devices[i], EGL_EXTENSIONS), "EGL_MESA_device_software");
        if (software == want_software) order.emplace_back(i, software);
      }
    }
    for (const auto& [index, software] : order) {
      const std::string what = std::string("EGL device ") + std::to_string(index) + (software ? " (software)" : " (hardware)");
      EGLDisplay display = get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[index], nullptr);
      if (try_display(display, what)) {
        ctx->info_.platform = "device";
        ctx->info_.device_index = index;
        ctx->info_.software = software;
        return ctx;
      }
    }
  } else {
    tried.push_back("no EGL device enumeration (EGL_EXT_device_enumeration, EGL_EXT_platform_device)");
  }

  // 2. The surfaceless platform: Mesa picks its own device.
  if (HasWord(client_extensions, "EGL_MESA_platform_surfaceless")) {
    EGLDisplay display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (try_display(display, "surfaceless platform")) {
      ctx->info_.platform = "surfaceless";
      ctx->info_.software = LooksSoftware(ctx->info_.gl_renderer);
      if (options.device != EglDevicePreference::kSoftwareOnly || ctx->info_.software) return ctx;
      tried.push_back("surfaceless platform: renderer '" + ctx->info_.gl_renderer + "' is not software");
      ctx.reset();  // tears the context down
    }
  } else {
    tried.push_back("no EGL_MESA_platform_surfaceless");
  }

  std::string message = "no usable EGL device for a headless GL context";
  for (const std::string& t : tried) message += "; " + t;
  return MakeError(ErrorKind::kEnvironment, message);
}

EglContext::~EglContext() {
  if (display_ == nullptr) return;
  const bool was_current = eglGetCurrentContext() == context_;
  if (was_current) eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(display_, context_);
  ReleaseDisplay(display_);
  // EGL keeps per-thread state until released; with nothing current any more, free it.
  if (was_current) eglReleaseThread();
}

Status EglContext::makeCurrent() {
  if (eglGetCurrentContext() == context_) return OkStatus();
  if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
    return MakeError(ErrorKind::kEnvironment, EglFailure("eglMakeCurrent"));
  return OkStatus();
}

Status EglContext::releaseCurrent() {
  if (eglGetCurrentContext() != context_) return OkStatus();
  if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT))
    return MakeError(ErrorKind::kEnvironment, EglFailure("eglMakeCurrent(EGL_NO_CONTEXT)"));
  return OkStatus();
}

std::string EglContext::description() const {
  std::string where = info_.platform == "device" ? "EGL device " + std::to_string(info_.device_index)
                                                 : std::string("EGL surfaceless platform");
  return where + (info_.software ? " (software)" : " (hardware)") + ", EGL vendor " + info_.egl_vendor +
         ", GL_RENDERER " + info_.gl_renderer + ", GL_VERSION " + info_.gl_version;
}

bool EglContext::hasGlExtension(std::string_view name) const {
  for (const std::string& e : gl_extensions_)
    if (e == name) return true;
  return false;
}

}  // namespace tessera
