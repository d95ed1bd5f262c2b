#include "core/LogEscape.h"

#include <gtest/gtest.h>

#include <string>

namespace tessera {
namespace {

TEST(LogEscape, PrintableAsciiAndUtf8PassThrough) {
  EXPECT_EQ(EscapeForLog("sick-front-left 0.5 m"), "sick-front-left 0.5 m");
  EXPECT_EQ(EscapeForLog("capteur-\xc3\xa9t\xc3\xa9 \xe2\x86\x92 \xf0\x9f\x9a\x97"),
            "capteur-\xc3\xa9t\xc3\xa9 \xe2\x86\x92 \xf0\x9f\x9a\x97");
  EXPECT_EQ(EscapeForLog(""), "");
}

// A newline would start a forged line; ESC [ 31 m recolours the terminal.
TEST(LogEscape, ANewlineAndAnEscapeSequenceInASensorIdAreEscaped) {
  const std::string id = "a\nTessera fusion: sensor 'b' is live\x1b[31m";
  const std::string line = EscapeForLog(id);
  EXPECT_EQ(line, "a\\nTessera fusion: sensor 'b' is live\\x1b[31m");
  EXPECT_EQ(line.find('\n'), std::string::npos);
  EXPECT_EQ(line.find('\x1b'), std::string::npos);
}

TEST(LogEscape, EveryControlCharacterIsEscaped) {
  EXPECT_EQ(EscapeForLog(std::string("\0\x01\x07\x08\x0b\x0c\x1f\x7f", 8)),
            "\\x00\\x01\\x07\\x08\\x0b\\x0c\\x1f\\x7f");
  EXPECT_EQ(EscapeForLog("\r\t"), "\\r\\t");
  // C1 controls in UTF-8 (U+0085 next line, U+009B CSI) and U+2028, U+2029.
  EXPECT_EQ(EscapeForLog("\xc2\x85\xc2\x9b\xe2\x80\xa8\xe2\x80\xa9"), "\\u0085\\u009b\\u2028\\u2029");
}

// The escape character itself is escaped, so that "\n" typed in an id reads back
// as two characters, not as an escaped newline.
TEST(LogEscape, ABackslashIsEscaped) { EXPECT_EQ(EscapeForLog("a\\nb"), "a\\\\nb"); }

TEST(LogEscape, BytesThatAreNotUtf8AreEscapedOneByOne) {
  EXPECT_EQ(EscapeForLog("\xff\xfe"), "\\xff\\xfe");
  EXPECT_EQ(EscapeForLog("a\xc3"), "a\\xc3");                // cut short
  EXPECT_EQ(EscapeForLog("\xc0\xaf"), "\\xc0\\xaf");         // overlong '/'
  EXPECT_EQ(EscapeForLog("\xe0\x80\xaf"), "\\xe0\\x80\\xaf");  // overlong '/', three bytes
  EXPECT_EQ(EscapeForLog("\xed\xa0\x80"), "\\xed\\xa0\\x80");  // a surrogate
  EXPECT_EQ(EscapeForLog("\xf4\x90\x80\x80"), "\\xf4\\x90\\x80\\x80");  // above U+10FFFF
  EXPECT_EQ(EscapeForLog("\xc3\x28"), "\\xc3(");             // a lead byte before ASCII
}

}  // namespace
}  // namespace tessera
