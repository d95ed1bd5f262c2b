#include "gateway/http/EarlyRefusal.h"

#include <strings.h>

#include <charconv>

#include "gateway/HttpServer.h"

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

bool IsGetOrHead(std::string_view m) { return m == "GET" || m == "HEAD"; }

// Whether "host[:port]" names this server.
bool IsThisServer(std::string_view authority, const std::string& bind_address, int port) {
  std::string_view host = authority;
  std::string_view port_text;
  if (!host.empty() && host.front() == '[') {  // [v6]:port
    const size_t close = host.find(']');
    if (close == std::string_view::npos) return false;
    port_text = host.substr(close + 1);
    host = host.substr(1, close - 1);
    if (!port_text.empty() && port_text.front() != ':') return false;
    if (!port_text.empty()) port_text.remove_prefix(1);
  } else if (const size_t colon = host.rfind(':'); colon != std::string_view::npos) {
    port_text = host.substr(colon + 1);
    host = host.substr(0, colon);
  }
  int p = 80;
  if (!port_text.empty()) {
    const auto [end, ec] = std::from_chars(port_text.data(), port_text.data() + port_text.size(), p);
    if (ec != std::errc() || end != port_text.data() + port_text.size()) return false;
  }
  if (p != port) return false;
  const std::string h(host);
  return strcasecmp(h.c_str(), "localhost") == 0 || IsLoopbackAddress(h) || h == bind_address;
}

}  // namespace

bool IsMethodToken(std::string_view method) {
  if (method.empty() || method.size() > 32) return false;  // no method of HTTP is longer
  for (unsigned char c : method)
    if (!IsTchar(c)) return false;
  return true;
}

bool IsRoutedMethod(std::string_view m) {
  return IsGetOrHead(m) || m == "POST" || m == "PUT" || m == "DELETE" || m == "OPTIONS" || m == "PATCH";
}

std::optional<RoutedTarget> SplitTarget(std::string_view target, const std::string& bind_address, int port) {
  RoutedTarget t;
  if (target.size() > 7 && strncasecmp(target.data(), "http://", 7) == 0) {
    const std::string_view rest = target.substr(7);
    const size_t slash = rest.find('/');
    const std::string_view authority = rest.substr(0, slash);
    if (!IsThisServer(authority, bind_address, port)) return std::nullopt;
    target = slash == std::string_view::npos ? std::string_view("/") : rest.substr(slash);
    t.absolute = true;
  }
  if (target.empty() || target.front() != '/') return std::nullopt;
  const size_t q = target.find('?');
  t.path = target.substr(0, q);
  t.query = q == std::string_view::npos ? std::string_view{} : target.substr(q + 1);
  return t;
}

Response RefusedBeforeRouting(int status, std::string why) { return Closing(TextResponse(status, std::move(why))); }

Response MethodNotRouted() {
  Response r = TextResponse(405, "method not allowed: only GET and HEAD");
  r.headers.emplace_back("Allow", "GET, HEAD");
  return Closing(std::move(r));
}

Response UnroutedTarget(std::string_view method) {
  if (!IsGetOrHead(method)) return MethodNotRouted();
  return Closing(TextResponse(400, "bad request: the request target must be a path on this server"));
}

}  // namespace tessera::http
