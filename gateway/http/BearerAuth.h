#pragma once
// The gateway's bearer-token check (RFC 6750). With a token, a request is let in
// when it carries "Authorization: Bearer <token>" or a "?token=<token>" query
// (browsers cannot set headers on <img> and WebSocket requests; the value is
// percent-decoded, '+' staying a plus); without one, every request is. The
// comparison takes the same time wherever the strings differ.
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

// The value of the first `name=` parameter of a query, percent-decoded only: a '+'
// stays a plus (form decoding would make it a space, and tokens hold '+'). False
// when the parameter is absent or holds a '%' not followed by two hex digits.
bool QueryValue(std::string_view query, std::string_view name, std::string* value);
// Whether the query has a `name=` parameter (whatever its value).
bool HasQueryParameter(std::string_view query, std::string_view name);
// %XX escapes decoded, nothing else; false on a malformed escape.
bool PercentDecode(std::string_view in, std::string* out);

// Equal strings, in a time that depends on the lengths only (not on where they differ).
bool ConstantTimeEquals(std::string_view a, std::string_view b);

}  // namespace tessera::http
