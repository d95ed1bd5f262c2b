#pragma once
// Requests civetweb does not route, answered by the server rather than cut without
// a word. civetweb refuses some before routing and reports them through its
// http_error hook (an unknown method such as TRACE or BREW, a malformed head, a
// head too large, a timeout, an HTTP version it does not speak); others it parses
// and then drops without routing them or calling any hook: a request target that
// is not a path ("OPTIONS *", "GET *", an absolute URI for another host). Each gets
// one answer and its connection is closed.
#include <string_view>

#include "gateway/http/Response.h"

namespace tessera::http {

// RFC 9110 section 5.6.2: one or more tchar.
bool IsMethodToken(std::string_view method);

// Whether civetweb routes a request with this target: a path ("/..."). Absolute
// URIs for this server are routed too; this does not tell those apart.
bool IsOriginForm(std::string_view target);

// The answer to a request civetweb refused with `status` (http_error): 405 with
// "Allow: GET, HEAD" for a well-formed method other than GET and HEAD (civetweb
// refuses the methods it does not know with 400), else `status` with its reason.
// `method` may be null (the request line did not parse). Closes the connection.
Response RefusedBeforeRouting(int status, const char* method);

// The answer to a parsed request whose target civetweb did not route: 405 with
// Allow for a method other than GET and HEAD ("OPTIONS *"), else 400. Closes the
// connection.
Response UnroutedTarget(std::string_view method);

}  // namespace tessera::http
