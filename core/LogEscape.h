#pragma once
// A string from outside the process (a sensor id, a frame id, an error that quotes
// them) made safe to write into a log line: a newline in a sensor id must not start a
// forged log line, nor an escape sequence recolour or rewrite the operator's terminal.
// Control characters (C0, DEL and the C1 range), backslash and bytes that are not
// UTF-8 are written as escapes (\n, \r, \t, \\, \xHH; C1 and the Unicode line and
// paragraph separators as \uHHHH); printable UTF-8 passes through unchanged. The
// result is one line, and the original can be read back from it.
#include <string>
#include <string_view>

namespace tessera {

std::string EscapeForLog(std::string_view text);

}  // namespace tessera
