#include "core/LogEscape.h"

#include <cstdint>
#include <cstdio>

#include "core/Utf8.h"

namespace tessera {

namespace {

void AppendHexByte(std::string& out, unsigned char b) {
  char buf[5];
  std::snprintf(buf, sizeof buf, "\\x%02x", b);
  out += buf;
}

void AppendCodePoint(std::string& out, uint32_t cp) {
  char buf[7];
  std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(cp));
  out += buf;
}

}  // namespace

std::string EscapeForLog(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size();) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c < 0x80) {
      switch (c) {
        case '\n': out += "\\n"; break;
        case '\r': out += "\\r"; break;
        case '\t': out += "\\t"; break;
        case '\\': out += "\\\\"; break;
        default:
          if (c < 0x20 || c == 0x7f) AppendHexByte(out, c);
          else out += static_cast<char>(c);
      }
      ++i;
      continue;
    }
    uint32_t cp = 0;
    const size_t n = Utf8Sequence(text, i, cp);
    if (n == 0) {
      AppendHexByte(out, c);  // not UTF-8: the byte itself
      ++i;
      continue;
    }
    // C1 controls (U+0080..U+009F: U+009B is a terminal's CSI) and the line and
    // paragraph separators that some log viewers break lines at.
    if (cp <= 0x9f || cp == 0x2028 || cp == 0x2029) AppendCodePoint(out, cp);
    else out.append(text.substr(i, n));
    i += n;
  }
  return out;
}

}  // namespace tessera
