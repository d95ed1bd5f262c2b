#include "components/GzipLineStream.h"

#include <gtest/gtest.h>

#include <string>

#include "tests/components/CarmenTestSupport.h"

namespace tessera {
namespace {

using carmen_test::Compression;
using carmen_test::TempLog;
using Status = GzipLineStream::LineStatus;

GzipLineStream OpenStream(const std::string& path) {
  auto s = GzipLineStream::Open(path, "test log", 1 << 20);
  EXPECT_TRUE(s.ok()) << s.error().ToString();
  return std::move(*s);
}

TEST(GzipLineStream, EndAfterBytesEndsTheInputThereEvenInsideALine) {
  for (Compression c : {Compression::kPlain, Compression::kGzip}) {
    SCOPED_TRACE(c == Compression::kGzip ? "gzip" : "plain");
    // "abc\n" "defgh\n": a limit of 6 bytes ends inside the second line, which comes
    // back cut, as a last line without its '\n'.
    TempLog log("abc\ndefgh\nij\n", c);
    GzipLineStream s = OpenStream(log.path());
    s.endAfterBytes(6);
    ASSERT_EQ(s.readLine(), Status::kLine);
    EXPECT_EQ(s.line(), "abc");
    ASSERT_EQ(s.readLine(), Status::kLine);
    EXPECT_EQ(s.line(), "de");
    EXPECT_EQ(s.readLine(), Status::kEnd);
    EXPECT_EQ(s.bytesRead(), 6);
    EXPECT_FALSE(s.readError().has_value());
  }
}

TEST(GzipLineStream, EndAfterBytesBoundsTheReadOfAnEndlessLine) {
  // 3 MiB without a newline (beyond the first chunk Open reads ahead): with a limit
  // of 1 MiB the stream reads 1 MiB and reports the line as too long, not 3 MiB.
  TempLog log(std::string(size_t{3} << 20, 'z') + "\nlast\n", Compression::kPlain);
  auto opened = GzipLineStream::Open(log.path(), "test log", 4096);
  ASSERT_TRUE(opened.ok());
  opened->endAfterBytes(int64_t{1} << 20);
  EXPECT_EQ(opened->readLine(), Status::kTooLong);
  EXPECT_EQ(opened->readLine(), Status::kEnd);
  EXPECT_EQ(opened->bytesRead(), int64_t{1} << 20);
  // Without a limit the same file is read to its end.
  GzipLineStream whole = OpenStream(log.path());
  EXPECT_EQ(whole.readLine(), Status::kTooLong);
  ASSERT_EQ(whole.readLine(), Status::kLine);
  EXPECT_EQ(whole.line(), "last");
  EXPECT_EQ(whole.bytesRead(), (int64_t{3} << 20) + 6);
}

TEST(GzipLineStream, ALimitOfZeroIsAnEmptyInput) {
  TempLog log("abc\n", Compression::kPlain);
  GzipLineStream s = OpenStream(log.path());
  s.endAfterBytes(0);
  EXPECT_EQ(s.readLine(), Status::kEnd);
}

}  // namespace
}  // namespace tessera
