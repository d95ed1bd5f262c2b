// Bad-input matrix, row "CARMEN log file" (components/CarmenLogReader, docs/reliability.md).
// Every test reads a small log with bad lines mixed into good ones and checks: the
// error (kind, "line N: " and what is wrong), the reader's counters (stats().malformed,
// skipped_unknown, stamps_synthesised: `malformed` is the laser's summary counter),
// and that the scans (what becomes the map) are exactly those of the log without the
// bad lines.
#include <gtest/gtest.h>
#include <zlib.h>

#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stop_token>
#include <thread>
#include <string>
#include <vector>

#include "components/CarmenLogReader.h"
#include "components/FakeSensorModelSink.h"
#include "components/LaserPipeline.h"
#include "support/TempDir.h"
#include "tests/reliability/BadInputSupport.h"

namespace tessera {
namespace {


// A FLASER line of 5 ranges; `stamp` is written as given, so its text sets its resolution.
std::string Flaser(const std::string& ranges = "1.00 2.00 3.00 2.50 1.50", const std::string& pose = "1.0 2.0 0.5",
                   const std::string& stamp = "100.00") {
  return "FLASER 5 " + ranges + " " + pose + " 1.0 2.0 0.5 " + stamp + " host " + stamp + "\n";
}

struct ReadResult {
  std::vector<CarmenScan> scans;
  CarmenStats stats;
  std::vector<CarmenLineError> errors;
  std::optional<Error> read_error;
};

ReadResult ReadAll(const std::string& path, CarmenReaderOptions options = {}) {
  ReadResult r;
  auto reader = CarmenLogReader::Open(path, options);
  EXPECT_TRUE(reader.ok()) << reader.error().ToString();
  if (!reader) return r;
  while (auto s = reader->nextScan()) r.scans.push_back(std::move(*s));
  r.stats = reader->stats();
  r.errors = reader->errors();
  r.read_error = reader->readError();
  return r;
}

// Same scans (ranges, geometry, poses, stamps) in the same order; line numbers may differ.
::testing::AssertionResult SameScans(const std::vector<CarmenScan>& a, const std::vector<CarmenScan>& b) {
  if (a.size() != b.size()) return ::testing::AssertionFailure() << a.size() << " scans vs " << b.size();
  for (size_t i = 0; i < a.size(); ++i) {
    const LaserScan &x = a[i].scan, &y = b[i].scan;
    if (x.ranges_m != y.ranges_m || x.max_range_m != y.max_range_m || x.stamp_s != y.stamp_s ||
        x.geometry.beam_count != y.geometry.beam_count || x.T_world_vehicle.x_m != y.T_world_vehicle.x_m ||
        x.T_world_vehicle.y_m != y.T_world_vehicle.y_m || x.T_world_vehicle.yaw_rad != y.T_world_vehicle.yaw_rad)
      return ::testing::AssertionFailure() << "scan " << i << " differs";
  }
  return ::testing::AssertionSuccess();
}

// The clean log the bad lines are inserted into: three good scans.
std::vector<std::string> GoodLines() {
  return {Flaser("1.00 2.00 3.00 2.50 1.50", "1.0 2.0 0.5", "100.00"),
          Flaser("1.10 2.10 3.10 2.60 1.60", "1.1 2.0 0.5", "100.20"),
          Flaser("1.20 2.20 3.20 2.70 1.70", "1.2 2.0 0.5", "100.40")};
}

// Writes the good lines with `bad` inserted after the first one (so the bad lines are
// lines 2.. and the reader must carry on after them).
std::string WithBadLines(const TempDir& dir, const std::vector<std::string>& bad) {
  std::vector<std::string> good = GoodLines();
  std::string text = good[0];
  for (const std::string& b : bad) text += b;
  for (size_t i = 1; i < good.size(); ++i) text += good[i];
  return dir.write("bad.log", text);
}

std::vector<CarmenScan> CleanScans(const TempDir& dir) {
  std::string text;
  for (const std::string& g : GoodLines()) text += g;
  return ReadAll(dir.write("clean.log", text)).scans;
}

// Checks the i-th kept error: kind, its line number and a phrase of its message.
void ExpectLineError(const ReadResult& r, size_t i, ErrorKind kind, int64_t line, const std::string& what) {
  ASSERT_LT(i, r.errors.size());
  const CarmenLineError& e = r.errors[i];
  EXPECT_EQ(e.line_number, line);
  EXPECT_EQ(e.error.kind, kind) << e.error.message;
  EXPECT_EQ(e.error.message.rfind("line " + std::to_string(line) + ": ", 0), 0u) << e.error.message;
  EXPECT_NE(e.error.message.find(what), std::string::npos) << e.error.message;
}

TEST(BadInput, Carmen_Truncated) {
  TempDir dir;
  // A line cut in the middle (the last scan of a log killed while writing, or a cut copy).
  const ReadResult r = ReadAll(WithBadLines(dir, {"FLASER 5 1.00 2.00 3.0\n"}));
  EXPECT_EQ(r.stats.malformed, 1);
  ExpectLineError(r, 0, ErrorKind::kInconsistent, 2, "declares 5 ranges but 3 fields follow");
  EXPECT_TRUE(SameScans(r.scans, CleanScans(dir)));

  // A gzipped log cut in the middle: the scans before the cut come out, then readError.
  std::string text;
  for (int i = 0; i < 2000; ++i)
    text += Flaser("1.00 2.00 3.00 2.50 1.50", "1.0 2.0 0.5", std::to_string(100 + i) + ".00");
  const std::string gz = dir.file("cut.log.gz");
  gzFile f = gzopen(gz.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(gzwrite(f, text.data(), static_cast<unsigned>(text.size())), static_cast<int>(text.size()));
  gzclose(f);
  std::string bytes;
  {
    std::ifstream in(gz, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const ReadResult cut = ReadAll(dir.write("cut2.log.gz", bytes.substr(0, bytes.size() / 2)));
  ASSERT_TRUE(cut.read_error.has_value());
  EXPECT_EQ(cut.read_error->kind, ErrorKind::kIo);
  EXPECT_NE(cut.read_error->message.find("cut2.log.gz"), std::string::npos) << cut.read_error->message;
  EXPECT_GT(cut.scans.size(), 0u);
  EXPECT_LT(cut.scans.size(), 2000u);
  // What was returned is a prefix of the whole log, read correctly up to the cut (the
  // last line before the cut may itself be cut: then it is counted malformed).
  const ReadResult whole = ReadAll(dir.write("whole.log", text));
  ASSERT_EQ(whole.scans.size(), 2000u);
  EXPECT_TRUE(SameScans(cut.scans, std::vector<CarmenScan>(whole.scans.begin(),
                                                           whole.scans.begin() + static_cast<long>(cut.scans.size()))));
  EXPECT_LE(cut.stats.malformed, 1);
}

TEST(BadInput, Carmen_Oversized) {
  TempDir dir;
  CarmenReaderOptions o;
  o.max_line_bytes = 4096;
  std::string huge = "FLASER 2000";
  for (int i = 0; i < 2000; ++i) huge += " 1.00";
  huge += " 1 2 0 1 2 0 100.1 host 100.1\n";  // 10 KB, over the 4 KB limit
  const ReadResult r = ReadAll(WithBadLines(dir, {huge, "FLASER 70000 1.0 2.0\n"}), o);
  EXPECT_EQ(r.stats.malformed, 2);
  ExpectLineError(r, 0, ErrorKind::kOutOfRange, 2, "longer than 4096 bytes");
  // A declared count beyond the largest scan is refused before anything is allocated.
  ExpectLineError(r, 1, ErrorKind::kOutOfRange, 3, "declares 70000 ranges; accepted 2..65535");
  EXPECT_TRUE(SameScans(r.scans, CleanScans(dir)));
}

TEST(BadInput, Carmen_NaN) {
  TempDir dir;
  const ReadResult r = ReadAll(WithBadLines(dir, {Flaser("1.00 nan 3.00 2.50 1.50"), Flaser("1.00 2.00 inf 2.50 1.50"),
                                                  Flaser("1.00 2.00 3.00 2.50 1.50", "1.0 2.0 -inf")}));
  EXPECT_EQ(r.stats.malformed, 3);
  ExpectLineError(r, 0, ErrorKind::kOutOfRange, 2, "range 1 'nan' is not finite");
  ExpectLineError(r, 1, ErrorKind::kOutOfRange, 3, "range 2 'inf' is not finite");
  ExpectLineError(r, 2, ErrorKind::kOutOfRange, 4, "pose theta '-inf' is not finite");
  EXPECT_TRUE(SameScans(r.scans, CleanScans(dir)));
}

TEST(BadInput, Carmen_Negative) {
  TempDir dir;
  const ReadResult r = ReadAll(WithBadLines(dir, {Flaser("1.00 -2.00 3.00 2.50 1.50"), "FLASER -5 1 2 3\n"}));
  EXPECT_EQ(r.stats.malformed, 2);
  ExpectLineError(r, 0, ErrorKind::kOutOfRange, 2, "range 1 '-2.00' is negative");
  ExpectLineError(r, 1, ErrorKind::kOutOfRange, 3, "declares -5 ranges");
  EXPECT_TRUE(SameScans(r.scans, CleanScans(dir)));

  // A negative stamp is not an error of the line: the scan is kept with a synthesised
  // stamp (previous + nominal period), and counted.
  std::string text = GoodLines()[0] + Flaser("1.1 2.1 3.1 2.6 1.6", "1.1 2.0 0.5", "-5.00");
  const ReadResult s = ReadAll(dir.write("negstamp.log", text));
  ASSERT_EQ(s.scans.size(), 2u);
  EXPECT_EQ(s.scans[1].stamp_source, StampSource::kSynthesised);
  EXPECT_EQ(s.scans[1].stamp_issue, CarmenStampIssue::kNotPositive);
  EXPECT_DOUBLE_EQ(s.scans[1].scan.stamp_s, 100.0 + CarmenReaderOptions{}.nominal_scan_period_s);
  EXPECT_EQ(s.stats.stamps_synthesised, 1);
  EXPECT_EQ(s.stats.malformed, 0);
}

TEST(BadInput, Carmen_InconsistentSizes) {
  TempDir dir;
  // Declares 5 ranges, carries 6; and a ROBOTLASER1 whose remission count contradicts the fields.
  const std::string extra = "FLASER 5 1.00 2.00 3.00 2.50 1.50 9.99 1.0 2.0 0.5 1.0 2.0 0.5 100.10 host 100.10\n";
  const std::string robot =
      "ROBOTLASER1 0 -1.5708 3.14159 0.785398 81.9 0.01 0 5 1 2 3 2.5 1.5 7 0.5 0.5 "
      "1 2 0.5 1 2 0.5 0 0 0 0 0 100.10 host 100.10\n";
  const ReadResult r = ReadAll(WithBadLines(dir, {extra, robot}));
  EXPECT_EQ(r.stats.malformed, 2);
  ExpectLineError(r, 0, ErrorKind::kInconsistent, 2, "1 extra field(s)");
  ExpectLineError(r, 1, ErrorKind::kInconsistent, 3, "declares 5 ranges and 7 remissions");
  EXPECT_TRUE(SameScans(r.scans, CleanScans(dir)));
}

TEST(BadInput, Carmen_UnknownEnum) {
  TempDir dir;
  // The log's "enum" is its record type. A well-formed type this reader does not use is
  // skipped and counted (real logs carry RLASER, TRUEPOS, SYNC...); a token that is not
  // a record type at all is malformed.
  const ReadResult r = ReadAll(WithBadLines(dir, {"FOOLASER 1 2 3\n", "flaser 5 1 2 3 4 5\n"}));
  EXPECT_EQ(r.stats.skipped_unknown, 1);
  EXPECT_EQ(r.stats.malformed, 1);
  ExpectLineError(r, 0, ErrorKind::kParse, 3, "not a CARMEN record (starts with 'flaser')");
  EXPECT_TRUE(SameScans(r.scans, CleanScans(dir)));

  // The reader's own enum option out of its range is refused at Open.
  CarmenReaderOptions o;
  o.no_return_rule = static_cast<NoReturnRule>(7);
  auto reader = CarmenLogReader::Open(dir.file("bad.log"), o);
  ASSERT_FALSE(reader.ok());
  EXPECT_EQ(reader.error().kind, ErrorKind::kInvalidArgument);
  EXPECT_NE(reader.error().message.find("no_return_rule"), std::string::npos);
}

TEST(BadInput, Carmen_DuplicateOrOutOfOrder) {
  TempDir dir;
  // A log has no sequence numbers: its order is its stamps. A repeated stamp and one
  // going back are not trusted; those scans get synthesised stamps, so the emitted
  // stamps strictly increase, and the next good stamp is used again.
  std::string text = GoodLines()[0];                               // 100.00
  text += Flaser("1.1 2.1 3.1 2.6 1.6", "1.1 2.0 0.5", "100.00");  // duplicate
  text += Flaser("1.2 2.2 3.2 2.7 1.7", "1.2 2.0 0.5", "99.50");   // back
  text += Flaser("1.3 2.3 3.3 2.8 1.8", "1.3 2.0 0.5", "101.00");  // good again
  const ReadResult r = ReadAll(dir.write("order.log", text));
  ASSERT_EQ(r.scans.size(), 4u);
  EXPECT_EQ(r.scans[1].stamp_issue, CarmenStampIssue::kNotAfterPrevious);
  EXPECT_EQ(r.scans[2].stamp_issue, CarmenStampIssue::kNotAfterPrevious);
  EXPECT_DOUBLE_EQ(r.scans[1].scan.stamp_s, 100.2);
  EXPECT_DOUBLE_EQ(r.scans[2].scan.stamp_s, 100.4);
  EXPECT_EQ(r.scans[3].stamp_source, StampSource::kRecorded);
  EXPECT_DOUBLE_EQ(r.scans[3].scan.stamp_s, 101.0);
  EXPECT_EQ(r.stats.stamps_synthesised, 2);
  EXPECT_EQ(r.stats.malformed, 0);
  EXPECT_STREQ(ToString(r.scans[1].stamp_issue), "not after the previous scan");
}

TEST(BadInput, Carmen_FarTimestamps) {
  TempDir dir;
  // No wall clock: the logs are years old. Far future = at or beyond 2^32 s, or more than
  // max_stamp_step_s after the previous scan; far past = before the previous scan. Each
  // such scan gets a synthesised stamp and the time base stays, so good stamps after it
  // are used (one wild stamp no longer pushes the rest of the log "into the past").
  std::string text = GoodLines()[0];                                      // 100.00
  text += Flaser("1.1 2.1 3.1 2.6 1.6", "1.1 2.0 0.5", "5000000000.00");  // beyond 2^32 s
  text += Flaser("1.2 2.2 3.2 2.7 1.7", "1.2 2.0 0.5", "100.60");         // good
  text += Flaser("1.3 2.3 3.3 2.8 1.8", "1.3 2.0 0.5", "9000.00");        // 2.5 h ahead
  text += Flaser("1.4 2.4 3.4 2.9 1.9", "1.4 2.0 0.5", "101.00");         // good
  text += Flaser("1.5 2.5 3.5 3.0 2.0", "1.5 2.0 0.5", "0.01");           // far in the past
  text += Flaser("1.6 2.6 3.6 3.1 2.1", "1.6 2.0 0.5", "101.40");         // good
  const ReadResult r = ReadAll(dir.write("far.log", text));
  ASSERT_EQ(r.scans.size(), 7u);
  const std::vector<CarmenStampIssue> issues = {CarmenStampIssue::kNone, CarmenStampIssue::kBeyondMax,
                                                CarmenStampIssue::kNone, CarmenStampIssue::kStepTooLarge,
                                                CarmenStampIssue::kNone, CarmenStampIssue::kNotAfterPrevious,
                                                CarmenStampIssue::kNone};
  const std::vector<double> stamps = {100.0, 100.2, 100.6, 100.8, 101.0, 101.2, 101.4};
  for (size_t i = 0; i < issues.size(); ++i) {
    EXPECT_EQ(r.scans[i].stamp_issue, issues[i]) << "scan " << i << ": " << ToString(r.scans[i].stamp_issue);
    EXPECT_NEAR(r.scans[i].scan.stamp_s, stamps[i], 1e-9) << "scan " << i;
  }
  EXPECT_EQ(r.stats.stamps_synthesised, 3);
  EXPECT_EQ(r.stats.malformed, 0);

  // The step limit is an option, validated like the others.
  CarmenReaderOptions o;
  o.max_stamp_step_s = -1.0;
  auto bad = CarmenLogReader::Open(dir.file("far.log"), o);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("max_stamp_step_s"), std::string::npos);
}


// --- Inputs that would hang, beams beyond the sensor, no-return sentinels ----------------

TEST(BadInput, Carmen_NotARegularFile) {
  // A character device (an endless stream of zeros) is refused at Open with a clear
  // error instead of being read for ever.
  const auto r = CarmenLogReader::Open("/dev/zero");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kIo);
  EXPECT_NE(r.error().message.find("not a regular file"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("/dev/zero"), std::string::npos) << r.error().message;

  // A FIFO with no writer: refused at once, not blocked in the open.
  TempDir dir;
  const std::string fifo = dir.file("log.fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const auto f = CarmenLogReader::Open(fifo);
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.error().message.find("not a regular file (a FIFO)"), std::string::npos) << f.error().message;
}

TEST(BadInput, Carmen_EndlessLine) {
  TempDir dir;
  // 64 MiB of zeros with no newline, then good lines: one line far over the limit. It is
  // skipped up to its newline without being kept (the reader's memory stays at its read
  // chunk), reported with its number, and the scans after it are read.
  std::string text(size_t{64} << 20, '\0');
  text += "\n";
  for (const std::string& g : GoodLines()) text += g;
  const ReadResult r = ReadAll(dir.write("zeros.log", text));
  EXPECT_EQ(r.stats.malformed, 1);
  ExpectLineError(r, 0, ErrorKind::kOutOfRange, 1, "longer than 1048576 bytes");
  EXPECT_TRUE(SameScans(r.scans, CleanScans(dir)));

  // 8 GiB with no newline (sparse): a stop request ends the read within a chunk, not
  // at the end of the line.
  const std::string endless = dir.sparse("endless.log", int64_t{8} << 30);
  std::stop_source stop;
  auto reader = CarmenLogReader::Open(endless, {}, stop.get_token());
  ASSERT_TRUE(reader.ok()) << reader.error().ToString();
  std::thread stopper([&stop] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    stop.request_stop();
  });
  const auto before = std::chrono::steady_clock::now();
  EXPECT_FALSE(reader->nextScan(stop.get_token()).has_value());
  const auto took = std::chrono::steady_clock::now() - before;
  stopper.join();
  EXPECT_LT(took, std::chrono::milliseconds(1500));
  EXPECT_TRUE(reader->stopped());
  EXPECT_FALSE(reader->nextScan().has_value());  // stays stopped
}

TEST(BadInput, Carmen_BeamBeyondRange) {
  TempDir dir;
  // One beam at 9,999 m (a corrupt field): beyond what any laser of these logs measures.
  // The beam is bad (unknown), the rest of the scan is used, and the log's no-return
  // code (hence the next scans' max_range_m) is not taken from it.
  const ReadResult r = ReadAll(WithBadLines(dir, {Flaser("1.00 9999 3.00 2.50 1.50", "1.0 2.0 0.5", "100.10")}));
  ASSERT_EQ(r.scans.size(), 4u);
  const LaserScan& bad = r.scans[1].scan;
  EXPECT_EQ(bad.max_range_m, static_cast<double>(static_cast<float>(kCarmenDefaultMaxRangeM)));
  EXPECT_TRUE(std::isnan(bad.ranges_m[1]));
  EXPECT_FLOAT_EQ(bad.ranges_m[0], 1.0f);
  EXPECT_FLOAT_EQ(bad.ranges_m[4], 1.5f);
  for (const CarmenScan& s : r.scans)
    EXPECT_EQ(s.scan.max_range_m, static_cast<double>(static_cast<float>(kCarmenDefaultMaxRangeM)));
  EXPECT_EQ(r.stats.malformed, 0);
  EXPECT_EQ(r.stats.bad_beams, 1);
  EXPECT_EQ(r.scans[1].bad_beam_count, 1);
  ExpectLineError(r, 0, ErrorKind::kOutOfRange, 2, "1 reading(s) above the sensor's 100 m (first: range 1 = 9999 m)");
  // Every scan becomes a model: none is dropped for its one bad beam.
  FakeSensorModelSink sink;
  auto builder = LaserModelBuilder::Create({});
  ASSERT_TRUE(builder.ok());
  LaserPipeline pipeline("log", std::move(*builder), sink);
  for (const CarmenScan& s : r.scans) pipeline.publish(s.scan);
  EXPECT_EQ(pipeline.counters().published, 4u);
  EXPECT_EQ(pipeline.counters().scans_rejected, 0u);
}

// A log of `scans` FLASER lines of 8 beams whose readings vary from scan to scan.
// `beam` returns the text of beam b of scan i, or "" for the varying default.
template <class Beam>
std::string SyntheticLog(int scans, Beam beam) {
  std::string text;
  for (int i = 0; i < scans; ++i) {
    std::string ranges;
    for (int b = 0; b < 8; ++b) {
      std::string v = beam(i, b);
      if (v.empty()) v = std::to_string(1.0 + 0.37 * b + 0.011 * (i % 13)).substr(0, 5);
      ranges += (b ? " " : "") + v;
    }
    char stamp[32];
    std::snprintf(stamp, sizeof stamp, "%.2f", 100.0 + 0.2 * i);
    text += "FLASER 8 " + ranges + " 1.0 2.0 0.5 1.0 2.0 0.5 " + stamp + " host " + stamp + "\n";
  }
  return text;
}

TEST(BadInput, Carmen_NoReturnSentinel) {
  TempDir dir;
  // Saturated millimetre counters: 65.535 m (and 32.767 m) written for "no return" in
  // many scans, above every real reading of the log.
  for (const char* code : {"65.535", "32.767"}) {
    SCOPED_TRACE(code);
    const std::string text = SyntheticLog(40, [&](int i, int b) -> std::string {
      if (b == 3 && i % 2 == 0) return code;
      if (b == 6 && i % 3 == 0) return code;
      return "";
    });
    const ReadResult r = ReadAll(dir.write(std::string("sentinel-") + code + ".log", text));
    ASSERT_EQ(r.scans.size(), 40u);
    for (size_t i = 0; i < r.scans.size(); ++i) {
      const LaserScan& s = r.scans[i].scan;
      EXPECT_EQ(s.max_range_m, static_cast<double>(static_cast<float>(std::stod(code)))) << "scan " << i;
      const int expected = (i % 2 == 0 ? 1 : 0) + (i % 3 == 0 ? 1 : 0);
      EXPECT_EQ(r.scans[i].no_return_count, expected) << "scan " << i;
      if (i % 2 == 0) {
        EXPECT_GE(s.ranges_m[3], s.max_range_m) << "scan " << i;
      }
      EXPECT_LT(s.ranges_m[0], s.max_range_m);
    }
    EXPECT_EQ(r.stats.malformed, 0);
    EXPECT_EQ(r.stats.no_return_sentinel, 20 + 14);
  }

  // Only the code itself is no return: a later reading above it is a reading (a false
  // detection can cost the readings equal to the code, never the farther ones).
  std::string text = SyntheticLog(40, [](int i, int b) -> std::string { return b == 3 && i % 2 == 0 ? "65.535" : ""; });
  text += Flaser("1.00 70.0 3.00 2.50 1.50", "1.0 2.0 0.5", "200.00");
  const ReadResult over = ReadAll(dir.write("over.log", text));
  ASSERT_EQ(over.scans.size(), 41u);
  EXPECT_FLOAT_EQ(over.scans[40].scan.ranges_m[1], 70.0f);
  EXPECT_GT(over.scans[40].scan.max_range_m, 70.0);
  EXPECT_EQ(over.stats.bad_beams, 0);

  // What detection cannot know is given: kAtOrAbove turns detection off.
  CarmenReaderOptions given;
  given.no_return_rule = NoReturnRule::kAtOrAbove;
  given.no_return_at_or_above_m = 30.0;
  const ReadResult g = ReadAll(dir.file("over.log"), given);
  ASSERT_EQ(g.scans.size(), 41u);
  EXPECT_EQ(g.scans[0].scan.max_range_m, 30.0);
  EXPECT_EQ(g.scans[0].no_return_count, 1);
  EXPECT_EQ(g.stats.no_return_sentinel, 0);
}

TEST(BadInput, Carmen_ConstantWallIsNotASentinel) {
  TempDir dir;
  auto expect_no_sentinel = [&](const std::string& name, const std::string& text) {
    SCOPED_TRACE(name);
    const ReadResult r = ReadAll(dir.write(name, text));
    ASSERT_EQ(r.scans.size(), 40u);
    EXPECT_EQ(r.stats.no_return_sentinel, 0);
    for (const CarmenScan& s : r.scans) {
      EXPECT_EQ(s.no_return_count, 0);
      EXPECT_EQ(s.scan.max_range_m, static_cast<double>(static_cast<float>(kCarmenDefaultMaxRangeM)));
    }
  };
  // A wall at exactly 8.00 m in every scan, and once a reading beyond it (a door):
  // the wall is not above every other reading.
  expect_no_sentinel("door.log", SyntheticLog(40, [](int i, int b) -> std::string {
                       if (b == 7) return "8.00";
                       if (b == 2 && i == 17) return "9.50";
                       return "";
                     }));
  // The log's largest reading recurs exactly, but in 2 scans of 40: not many.
  expect_no_sentinel("rare.log", SyntheticLog(40, [](int i, int b) -> std::string {
                       if (b == 7 && (i == 5 || i == 30)) return "12.00";
                       return "";
                     }));
  // A wall at exactly 8.00 m in every scan, above every other reading but with real
  // readings just below it (the same wall seen at 7.97..7.99): a measured surface, not
  // a code apart from the readings.
  expect_no_sentinel("wall.log", SyntheticLog(40, [](int i, int b) -> std::string {
                       if (b == 7) return "8.00";
                       if (b == 6) return i % 3 == 0 ? "7.97" : (i % 3 == 1 ? "7.98" : "7.99");
                       return "";
                     }));
}

}  // namespace
}  // namespace tessera
