#include "gateway/http/BearerAuth.h"

#include <CivetServer.h>

#include <algorithm>

namespace tessera::http {

bool BearerAuth::ValidTokenChars(std::string_view t) {
  for (unsigned char c : t) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' ||
                    c == '.' || c == '_' || c == '~' || c == '+' || c == '/' || c == '=';
    if (!ok) return false;
  }
  return true;
}

bool ConstantTimeEquals(std::string_view a, std::string_view b) {
  const size_t n = std::max(a.size(), b.size());
  unsigned diff = a.size() == b.size() ? 0u : 1u;
  for (size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= static_cast<unsigned>(x ^ y);
  }
  return diff == 0;
}

bool BearerAuth::authorized(const Request& rq) const {
  if (token_.empty()) return true;
  bool ok = false;
  if (rq.authorization != nullptr) {
    std::string_view a = rq.authorization;
    constexpr std::string_view kBearer = "Bearer ";
    if (a.size() > kBearer.size() && a.substr(0, kBearer.size()) == kBearer) {
      ok = ConstantTimeEquals(a.substr(kBearer.size()), token_);
    }
  }
  if (!ok && !rq.query.empty()) {
    char buf[300];
    const std::string q(rq.query);
    const int n = mg_get_var(q.data(), q.size(), "token", buf, sizeof buf);
    if (n >= 0) ok = ConstantTimeEquals(std::string_view(buf, static_cast<size_t>(n)), token_);
  }
  return ok;
}

Response BearerAuth::Unauthorized() {
  Response r = TextResponse(401, "unauthorized: send Authorization: Bearer <token> (or ?token=)");
  r.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"tessera\"");
  return r;
}

}  // namespace tessera::http
