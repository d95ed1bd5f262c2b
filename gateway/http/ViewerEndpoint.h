#pragma once
// / and /index.html: the viewer page (gateway/web/index.html, docs/viewer.md),
// embedded in the binary at build time (gateway/web/viewer.cmake).
#include <string_view>

#include "gateway/http/Response.h"

namespace tessera::http {

class ViewerEndpoint {
 public:
  static bool Serves(std::string_view path) { return path == "/" || path == "/index.html"; }
  static Response Get();
};

}  // namespace tessera::http
