// core/Utf8.h against RFC 3629's table and its examples of ill-formed sequences.
#include "core/Utf8.h"

#include <gtest/gtest.h>

#include <string>

namespace tessera {
namespace {

TEST(Utf8, TakesWellFormedTextOfEveryLength) {
  EXPECT_TRUE(IsUtf8(""));
  EXPECT_TRUE(IsUtf8("lms-front/laser_0"));
  EXPECT_TRUE(IsUtf8("caf\xc3\xa9"));                    // U+00E9
  EXPECT_TRUE(IsUtf8("\xe2\x82\xac"));                   // U+20AC
  EXPECT_TRUE(IsUtf8("\xf0\x9f\xa4\x96"));               // U+1F916
  EXPECT_TRUE(IsUtf8("\xf4\x8f\xbf\xbf"));               // U+10FFFF, the last code point
  EXPECT_TRUE(IsUtf8(std::string("a\0b", 3)));           // NUL is a code point
  uint32_t cp = 0;
  EXPECT_EQ(Utf8Sequence("\xe2\x82\xac", 0, cp), 3u);
  EXPECT_EQ(cp, 0x20acu);
  EXPECT_EQ(Utf8Sequence("a", 0, cp), 0u);  // ASCII is not a multi-byte sequence
}

TEST(Utf8, RefusesIllFormedSequences) {
  EXPECT_FALSE(IsUtf8("\x80"));                    // a continuation byte alone
  EXPECT_FALSE(IsUtf8("lms\xff"));                 // never in UTF-8
  EXPECT_FALSE(IsUtf8("\xc3"));                    // cut short at the end
  EXPECT_FALSE(IsUtf8("\xc3(x"));                  // a lead byte without its continuation
  EXPECT_FALSE(IsUtf8("\xc0\xaf"));                // overlong '/'
  EXPECT_FALSE(IsUtf8("\xe0\x80\xaf"));            // overlong '/', three bytes
  EXPECT_FALSE(IsUtf8("\xed\xa0\x80"));            // U+D800, a surrogate
  EXPECT_FALSE(IsUtf8("\xf4\x90\x80\x80"));        // U+110000, past the last code point
  EXPECT_FALSE(IsUtf8("\xf8\x88\x80\x80\x80"));    // five-byte forms are gone
}

}  // namespace
}  // namespace tessera
