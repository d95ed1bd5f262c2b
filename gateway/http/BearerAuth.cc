#include "gateway/http/BearerAuth.h"

#include <algorithm>
#include <optional>

namespace tessera::http {

bool BearerAuth::ValidTokenChars(std::string_view t) {
  for (unsigned char c : t) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' ||
                    c == '.' || c == '_' || c == '~' || c == '+' || c == '/' || c == '=';
    if (!ok) return false;
  }
  return true;
}

namespace {

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

bool PercentDecode(std::string_view in, std::string* out) {
  out->clear();
  out->reserve(in.size());
  for (size_t i = 0; i < in.size(); ++i) {
    if (in[i] != '%') {
      *out += in[i];
      continue;
    }
    if (i + 2 >= in.size()) return false;  // a '%' without two digits after it
    const int hi = HexDigit(in[i + 1]), lo = HexDigit(in[i + 2]);
    if (hi < 0 || lo < 0) return false;
    *out += static_cast<char>(hi * 16 + lo);
    i += 2;
  }
  return true;
}

namespace {

// The raw value of the first `name=` parameter.
std::optional<std::string_view> RawParameter(std::string_view query, std::string_view name) {
  while (!query.empty()) {
    const size_t amp = query.find('&');
    const std::string_view pair = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    const size_t eq = pair.find('=');
    if (eq != std::string_view::npos && pair.substr(0, eq) == name) return pair.substr(eq + 1);
  }
  return std::nullopt;
}

}  // namespace

bool QueryValue(std::string_view query, std::string_view name, std::string* value) {
  const std::optional<std::string_view> raw = RawParameter(query, name);
  return raw && PercentDecode(*raw, value);
}

bool HasQueryParameter(std::string_view query, std::string_view name) { return RawParameter(query, name).has_value(); }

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
  if (!rq.authorization.empty()) {
    std::string_view a = rq.authorization;
    constexpr std::string_view kBearer = "Bearer ";
    if (a.size() > kBearer.size() && a.substr(0, kBearer.size()) == kBearer) {
      ok = ConstantTimeEquals(a.substr(kBearer.size()), token_);
    }
  }
  if (!ok && !rq.query.empty()) {
    std::string value;
    if (QueryValue(rq.query, "token", &value)) ok = ConstantTimeEquals(value, token_);
  }
  return ok;
}

Response BearerAuth::Unauthorized() {
  Response r = TextResponse(401, "unauthorized: send Authorization: Bearer <token> (or ?token=)");
  r.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"tessera\"");
  return r;
}

}  // namespace tessera::http
