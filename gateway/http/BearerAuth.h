#pragma once
// The gateway's bearer-token check (RFC 6750). With a token, a request is let in
// when it carries "Authorization: Bearer <token>" or a "?token=<token>" query
// (browsers cannot set headers on <img> and WebSocket requests); without one,
// every request is. The comparison takes the same time wherever the strings differ.
#include <string>
#include <string_view>

#include "gateway/http/Request.h"
#include "gateway/http/Response.h"

namespace tessera::http {

class BearerAuth {
 public:
  explicit BearerAuth(std::string token) : token_(std::move(token)) {}

  bool authorized(const Request& rq) const;
  // 401 with "WWW-Authenticate: Bearer realm=...".
  static Response Unauthorized();
  // Whether every character is of RFC 6750's b64token: [A-Za-z0-9-._~+/=].
  static bool ValidTokenChars(std::string_view token);

 private:
  const std::string token_;  // empty: no check
};

// Equal strings, in a time that depends on the lengths only (not on where they differ).
bool ConstantTimeEquals(std::string_view a, std::string_view b);

}  // namespace tessera::http
