#include "gateway/http/EarlyRefusal.h"

#include <string>

namespace tessera::http {

namespace {

bool IsTchar(unsigned char c) {
  if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9')) return true;
  return std::string_view("!#$%&'*+-.^_`|~").find(static_cast<char>(c)) != std::string_view::npos;
}

Response Closing(Response r) {
  r.close_connection = true;
  return r;
}

Response MethodNotAllowed() {
  Response r = TextResponse(405, "method not allowed: only GET and HEAD");
  r.headers.emplace_back("Allow", "GET, HEAD");
  return Closing(std::move(r));
}

bool IsGetOrHead(std::string_view m) { return m == "GET" || m == "HEAD"; }

}  // namespace

bool IsMethodToken(std::string_view method) {
  if (method.empty() || method.size() > 32) return false;  // no method of HTTP is longer
  for (unsigned char c : method)
    if (!IsTchar(c)) return false;
  return true;
}

bool IsOriginForm(std::string_view target) { return !target.empty() && target.front() == '/'; }

Response RefusedBeforeRouting(int status, const char* method) {
  if (status == 400 && method != nullptr && IsMethodToken(method) && !IsGetOrHead(method)) return MethodNotAllowed();
  std::string why;
  switch (status) {
    case 400: why = "bad request: malformed request line or header"; break;
    case 408: why = "request timeout: the request did not arrive in time"; break;
    case 411: why = "length required: Content-Length malformed"; break;
    case 413: why = "request head too large"; break;
    case 505: why = "HTTP version not supported: HTTP/1.0 and HTTP/1.1 only"; break;
    default: why = "request refused before routing"; break;
  }
  return Closing(TextResponse(status, why));
}

Response UnroutedTarget(std::string_view method) {
  if (!IsGetOrHead(method)) return MethodNotAllowed();
  return Closing(TextResponse(400, "bad request: the request target must be a path on this server"));
}

}  // namespace tessera::http
