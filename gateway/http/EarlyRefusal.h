#pragma once
// Requests answered before the router sees them, each once, and their connection
// closed: a head that does not parse, is cut short or too large; an HTTP version
// other than 1.0 and 1.1; a method the router does not take (TRACE, which echoes
// the request back and so its cookies and tokens; CONNECT, a tunnel; and any method
// HTTP does not define, whose framing rules the server cannot know); a request target
// that is not a path on this server ("OPTIONS *", "GET *", an absolute URI for
// another host). Counted in HttpCounters::rejected_before_routing.
#include <optional>
#include <string>
#include <string_view>

#include "gateway/http/Response.h"

namespace tessera::http {

// RFC 9110 section 5.6.2: one or more tchar.
bool IsMethodToken(std::string_view method);

// The methods the router answers (GET and HEAD with content, the others of RFC 9110
// and RFC 5789 that act on a path with 405); the rest are refused before routing.
bool IsRoutedMethod(std::string_view method);

// A request target split for the router. Origin form ("/path?query") is routed; an
// absolute URI whose authority is this server (a loopback or the bound address, or
// "localhost", with the server's port) is routed by its path and closes the
// connection after the answer; anything else is not routed (nullopt).
struct RoutedTarget {
  std::string_view path, query;
  bool absolute = false;
};
std::optional<RoutedTarget> SplitTarget(std::string_view target, const std::string& bind_address, int port);

// `status` with a short reason, closing the connection.
Response RefusedBeforeRouting(int status, std::string why);
// 405 with "Allow: GET, HEAD", closing the connection.
Response MethodNotRouted();
// The answer to a target SplitTarget does not route: 405 with Allow for a method
// other than GET and HEAD ("OPTIONS *"), else 400. Closes the connection.
Response UnroutedTarget(std::string_view method);

}  // namespace tessera::http
