#pragma once
// UTF-8 as RFC 3629 defines it: no overlong forms, no surrogates, nothing above
// U+10FFFF. Strings from the wire (sensor ids) are bytes; what is shown to people and
// written as JSON must be text.
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace tessera {

// The length of the well-formed sequence of two or more bytes at text[i] and its code
// point; 0 where the bytes there are not one (an ASCII byte included).
size_t Utf8Sequence(std::string_view text, size_t i, uint32_t& cp);
// Whether all of text is well-formed UTF-8.
bool IsUtf8(std::string_view text);

}  // namespace tessera
