#include "core/LogEscape.h"

#include <cstdint>
#include <cstdio>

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

// The length of the well-formed UTF-8 sequence of two or more bytes at text[i], and
// its code point; 0 where the bytes there are not one (RFC 3629: no overlong forms,
// no surrogates, nothing above U+10FFFF).
size_t Utf8Sequence(std::string_view text, size_t i, uint32_t& cp) {
  const auto byte = [&](size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char b0 = byte(i);
  size_t n = 0;
  uint32_t min = 0;
  if (b0 >= 0xc2 && b0 <= 0xdf) {
    n = 2, cp = b0 & 0x1fu, min = 0x80;
  } else if (b0 >= 0xe0 && b0 <= 0xef) {
    n = 3, cp = b0 & 0x0fu, min = 0x800;
  } else if (b0 >= 0xf0 && b0 <= 0xf4) {
    n = 4, cp = b0 & 0x07u, min = 0x10000;
  } else {
    return 0;
  }
  if (i + n > text.size()) return 0;
  for (size_t k = 1; k < n; ++k) {
    const unsigned char b = byte(i + k);
    if ((b & 0xc0u) != 0x80u) return 0;
    cp = (cp << 6) | (b & 0x3fu);
  }
  if (cp < min || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) return 0;
  return n;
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
