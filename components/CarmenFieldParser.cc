#include "components/CarmenFieldParser.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <system_error>

namespace tessera::carmen {

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

std::vector<std::string_view> Tokenize(std::string_view line) {
  std::vector<std::string_view> tokens;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsSpace(line[i])) ++i;
    const size_t start = i;
    while (i < line.size() && !IsSpace(line[i])) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

std::string Quote(std::string_view token) {
  constexpr size_t kMaxShown = 24;
  std::string out = "'";
  for (size_t i = 0; i < token.size() && i < kMaxShown; ++i) {
    const auto c = static_cast<unsigned char>(token[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      static const char* kHex = "0123456789abcdef";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 0xf];
    }
  }
  if (token.size() > kMaxShown) out += "...";
  out += "'";
  return out;
}

bool IsRecordType(std::string_view token) {
  if (token.empty() || !(token[0] >= 'A' && token[0] <= 'Z')) return false;
  return std::all_of(token.begin(), token.end(),
                     [](char c) { return (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_'; });
}

int StampResolutionExp10(std::string_view token) {
  size_t i = 0;
  if (i < token.size() && (token[i] == '-' || token[i] == '+')) ++i;
  int int_digits = 0, frac_digits = 0, leading_zeros = 0;
  bool seen_nonzero = false;
  auto digit = [&](char c) {
    if (!seen_nonzero && c == '0') ++leading_zeros;
    if (c != '0') seen_nonzero = true;
  };
  for (; i < token.size() && token[i] >= '0' && token[i] <= '9'; ++i, ++int_digits) digit(token[i]);
  if (i < token.size() && token[i] == '.')
    for (++i; i < token.size() && token[i] >= '0' && token[i] <= '9'; ++i, ++frac_digits) digit(token[i]);
  long exponent = 0;
  if (i < token.size() && (token[i] == 'e' || token[i] == 'E')) {
    ++i;
    bool negative = false;
    if (i < token.size() && (token[i] == '-' || token[i] == '+')) negative = token[i++] == '-';
    // Saturate: the value was finite, so a huge exponent only comes with many zeros.
    for (; i < token.size() && token[i] >= '0' && token[i] <= '9'; ++i)
      exponent = std::min(exponent * 10 + (token[i] - '0'), 100000L);
    if (negative) exponent = -exponent;
  }
  const long last_place = exponent - frac_digits;
  if (!seen_nonzero) return static_cast<int>(std::clamp(last_place, -100000L, 100000L));  // zero: stamp unusable anyway
  const long leading_place = exponent + int_digits - 1 - leading_zeros;
  return static_cast<int>(std::clamp(std::min(last_place, leading_place - 5), -100000L, 100000L));
}

Error CarmenFieldParser::error(ErrorKind kind, const std::string& what) const {
  return MakeError(kind, "line " + std::to_string(line_) + ": " + std::string(record_) + " " + what);
}

std::optional<Error> CarmenFieldParser::finite(std::string_view token, const std::string& name, double* out) const {
  const char* first = token.data();
  const char* last = token.data() + token.size();
  // from_chars rejects a leading '+', which some writers emit.
  if (first != last && *first == '+') ++first;
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(first, last, value, std::chars_format::general);
  if (ec == std::errc::result_out_of_range)
    return error(ErrorKind::kOutOfRange, name + " " + Quote(token) + " is not representable as a double");
  if (ec != std::errc() || ptr != last || first == last)
    return error(ErrorKind::kParse, name + " " + Quote(token) + " is not a number");
  if (!std::isfinite(value)) return error(ErrorKind::kOutOfRange, name + " " + Quote(token) + " is not finite");
  *out = value;
  return std::nullopt;
}

std::optional<Error> CarmenFieldParser::integer(std::string_view token, const std::string& name, int64_t* out) const {
  int64_t value = 0;
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (ec == std::errc::result_out_of_range)
    return error(ErrorKind::kOutOfRange, name + " " + Quote(token) + " is out of range");
  if (ec != std::errc() || ptr != token.data() + token.size())
    return error(ErrorKind::kParse, name + " " + Quote(token) + " is not an integer");
  *out = value;
  return std::nullopt;
}

std::optional<Error> CarmenFieldParser::range(std::string_view token, size_t index, double* out) const {
  const std::string name = "range " + std::to_string(index);
  if (auto e = finite(token, name, out)) return e;
  if (*out < 0.0) return error(ErrorKind::kOutOfRange, name + " " + Quote(token) + " is negative");
  return std::nullopt;
}

std::optional<Error> CarmenFieldParser::pose(const std::vector<std::string_view>& t, size_t at, const std::string& name,
                                             Pose2* out) const {
  if (auto e = finite(t[at], name + " x", &out->x_m)) return e;
  if (auto e = finite(t[at + 1], name + " y", &out->y_m)) return e;
  if (auto e = finite(t[at + 2], name + " theta", &out->yaw_rad)) return e;
  return std::nullopt;
}

std::optional<Error> CarmenFieldParser::trailer(const std::vector<std::string_view>& t, size_t at,
                                                CarmenStamp* out) const {
  if (auto e = finite(t[at], "ipc_timestamp", &out->value_s)) return e;
  out->resolution_exp10 = StampResolutionExp10(t[at]);
  double logger_s = 0.0;
  return finite(t[at + 2], "logger_timestamp", &logger_s);
}

std::string CarmenFieldParser::FieldCountMessage(size_t got, const std::string& expected) {
  return "expects " + expected + ", got " + std::to_string(got) + " fields";
}

std::optional<Error> CarmenFieldParser::declaredCount(const std::vector<std::string_view>& t, size_t at,
                                                      const std::string& what, int64_t min_count, size_t after,
                                                      int64_t* count) const {
  if (auto e = integer(t[at], what + " count", count)) return e;
  if (*count < min_count || *count > kCarmenMaxBeamCount)
    return error(ErrorKind::kOutOfRange, "declares " + std::to_string(*count) + " " + what + "; accepted " +
                                             std::to_string(min_count) + ".." + std::to_string(kCarmenMaxBeamCount));
  const size_t follow = t.size() - at - 1;
  const size_t need = static_cast<size_t>(*count) + after;
  if (follow < need)
    return error(ErrorKind::kInconsistent, "declares " + std::to_string(*count) + " " + what + " but " +
                                               std::to_string(follow) + " fields follow (need " +
                                               std::to_string(need) + ")");
  return std::nullopt;
}

std::optional<Error> CarmenFieldParser::noExtraFields(size_t got, size_t expected) const {
  if (got == expected) return std::nullopt;
  return error(ErrorKind::kInconsistent, "has " + std::to_string(got - expected) + " extra field(s) after " +
                                             "logger_timestamp (" + std::to_string(got) + " fields, expected " +
                                             std::to_string(expected) + ")");
}

std::optional<Error> CarmenFieldParser::ranges(const std::vector<std::string_view>& t, size_t at, int64_t count,
                                               std::vector<double>* out) const {
  out->resize(static_cast<size_t>(count));
  for (size_t i = 0; i < out->size(); ++i)
    if (auto e = range(t[at + i], i, &(*out)[i])) return e;
  return std::nullopt;
}

}  // namespace tessera::carmen
