#pragma once
// Pins the Mesa drivers loaded now, so that they stay loaded until the process exits.
//
// Why: eglTerminate() dlcloses Mesa's driver modules, and with them the data that still
// points at a few blocks Mesa allocated (2 x 56 bytes): LeakSanitizer, which looks for
// leaks at exit, then finds those blocks unreferenced and reports them, from "<unknown
// module>" (a frame no suppression can name). Pinned, the modules keep referencing them
// and nothing is reported. Harmless elsewhere: a driver that stays loaded costs nothing
// once its context is gone. Test-only: product code keeps the usual unload.
#include <dlfcn.h>
#include <link.h>

#include <string>
#include <vector>

namespace tessera {

// Returns how many driver modules it pinned (0 before any EGL display was initialised).
inline int KeepGlDriversLoaded() {
  std::vector<std::string> drivers;
  dl_iterate_phdr(
      [](dl_phdr_info* info, size_t, void* out) {
        const std::string name = info->dlpi_name != nullptr ? info->dlpi_name : "";
        if (name.find("_dri.so") != std::string::npos || name.find("libgallium") != std::string::npos ||
            name.find("libEGL_mesa") != std::string::npos || name.find("libglapi") != std::string::npos)
          static_cast<std::vector<std::string>*>(out)->push_back(name);
        return 0;
      },
      &drivers);
  int pinned = 0;
  for (const std::string& name : drivers)  // the handle is never closed: that is the pin
    if (dlopen(name.c_str(), RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE) != nullptr) ++pinned;
  return pinned;
}

}  // namespace tessera
