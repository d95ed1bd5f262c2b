// CarmenLogReader: options, geometry, poses, no-return codes, stamps, files and errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "components/CarmenLogReader.h"
#include "components/CarmenNoReturnSentinel.h"
#include "components/CarmenTestSupport.h"

namespace tessera {
namespace {

using namespace carmen_test;  // NOLINT(google-build-using-namespace): test helpers

// --- Options -----------------------------------------------------------------------------

TEST(CarmenReaderOptions, DefaultsAreValid) {
  const CarmenReaderOptions o;
  EXPECT_TRUE(o.validate().ok());
  EXPECT_EQ(o.no_return_rule, NoReturnRule::kKnownCodes);
  EXPECT_DOUBLE_EQ(o.nominal_scan_period_s, 0.2);
}

TEST(CarmenReaderOptions, RejectsBadValues) {
  CarmenReaderOptions o;
  o.nominal_scan_period_s = 0.0;
  EXPECT_EQ(o.validate().error().kind, ErrorKind::kInvalidArgument);
  o = {};
  o.nominal_scan_period_s = std::nan("");
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.no_return_at_or_above_m = -1.0;
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.max_line_bytes = 10;
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.no_return_rule = static_cast<NoReturnRule>(7);
  EXPECT_FALSE(o.validate().ok());
  for (double bad : {0.0, -1.0, 1e4, std::nan(""), static_cast<double>(INFINITY)}) {
    o = {};
    o.max_reading_m = bad;
    EXPECT_NE(o.validate().error().message.find("max_reading_m"), std::string::npos) << bad;
  }
  o = {};
  o.no_return_detect_scans = -1;
  EXPECT_NE(o.validate().error().message.find("no_return_detect_scans"), std::string::npos);
  o = {};
  o.no_return_detect_max_bytes = 0;
  EXPECT_NE(o.validate().error().message.find("no_return_detect_max_bytes"), std::string::npos);
}

TEST(CarmenLogReader, OpenRejectsInvalidOptions) {
  TempLog log("", Compression::kPlain);
  CarmenReaderOptions o;
  o.nominal_scan_period_s = -1.0;
  auto r = CarmenLogReader::Open(log.path(), o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kInvalidArgument);
}

// --- Reader: geometry, poses, no-return codes ---------------------------------------

TEST(CarmenLogReader, FlaserGeometryOddAndEvenCounts) {
  const std::string text = FlaserN(180, "1.5", "1.0") + "\n" + FlaserN(181, "1.5", "2.0") + "\n" +
                           FlaserN(360, "1.5", "3.0") + "\n" + FlaserN(361, "1.5", "4.0") + "\n";
  const auto scans = ReadText(text);
  ASSERT_EQ(scans.size(), 4u);
  const struct {
    int n;
    double step_deg, last_deg;
  } want[] = {{180, 1.0, 89.0}, {181, 1.0, 90.0}, {360, 0.5, 89.5}, {361, 0.5, 90.0}};
  for (size_t i = 0; i < 4; ++i) {
    const BeamGeometry& g = scans[i].scan.geometry;
    SCOPED_TRACE(want[i].n);
    EXPECT_EQ(g.beam_count, want[i].n);
    EXPECT_DOUBLE_EQ(g.first_angle_rad, -M_PI / 2);
    EXPECT_NEAR(g.angle_increment_rad, want[i].step_deg * kDeg, 1e-12);
    EXPECT_NEAR(g.beam_aperture_rad, want[i].step_deg * kDeg, 1e-12);
    EXPECT_NEAR(g.angleOf(g.beam_count - 1), want[i].last_deg * kDeg, 1e-9);
    EXPECT_TRUE(g.validate().ok());
    EXPECT_EQ(scans[i].scan.ranges_m.size(), static_cast<size_t>(want[i].n));
    EXPECT_EQ(scans[i].record, CarmenLaserRecord::kFlaser);
    EXPECT_EQ(scans[i].line_number, static_cast<int64_t>(i + 1));
  }
}

TEST(CarmenLogReader, FlaserPoseAndLaserOffsetParam) {
  const std::string text = Flaser({"1", "2"}, "1.0", "3 4 0.25") + "\n" +
                           "PARAM robot_frontlaser_offset -0.04 1071078718.462495 merci 1071078718.462494\n" +
                           Flaser({"1", "2"}, "2.0", "5 6 -0.5") + "\n" +
                           "PARAM robot_frontlaser_offset 0.1 nohost 0\n" + Flaser({"1", "2"}, "3.0") + "\n";
  const auto scans = ReadText(text);
  ASSERT_EQ(scans.size(), 3u);
  EXPECT_DOUBLE_EQ(scans[0].scan.T_world_vehicle.x_m, 3.0);
  EXPECT_DOUBLE_EQ(scans[0].scan.T_world_vehicle.y_m, 4.0);
  EXPECT_DOUBLE_EQ(scans[0].scan.T_world_vehicle.yaw_rad, 0.25);
  EXPECT_DOUBLE_EQ(scans[0].scan.T_vehicle_sensor.x_m, 0.0);
  EXPECT_DOUBLE_EQ(scans[1].scan.T_vehicle_sensor.x_m, -0.04);
  EXPECT_DOUBLE_EQ(scans[1].scan.T_vehicle_sensor.y_m, 0.0);
  EXPECT_DOUBLE_EQ(scans[1].scan.T_vehicle_sensor.yaw_rad, 0.0);
  EXPECT_DOUBLE_EQ(scans[1].scan.T_world_vehicle.yaw_rad, -0.5);
  EXPECT_DOUBLE_EQ(scans[2].scan.T_vehicle_sensor.x_m, 0.1);
}

TEST(CarmenLogReader, RobotLaser1GivesItsOwnGeometryAndMount) {
  // Laser 0.2 m ahead of the robot, robot at (1, 2) facing +y.
  const double yaw = M_PI / 2;
  const std::string robot = "1 2 " + std::to_string(yaw);
  const std::string laser = "1 2.2 " + std::to_string(yaw);
  const auto scans = ReadText(RobotLaser("3 1.0 2.0 81.9", "0", laser, robot) + "\n");
  ASSERT_EQ(scans.size(), 1u);
  const CarmenScan& s = scans[0];
  EXPECT_EQ(s.record, CarmenLaserRecord::kRobotLaser1);
  EXPECT_EQ(s.scan.geometry.beam_count, 3);
  EXPECT_DOUBLE_EQ(s.scan.geometry.first_angle_rad, -1.5707963);
  EXPECT_DOUBLE_EQ(s.scan.geometry.angle_increment_rad, 0.0174533);
  EXPECT_DOUBLE_EQ(s.scan.T_world_vehicle.x_m, 1.0);
  EXPECT_NEAR(s.scan.T_vehicle_sensor.x_m, 0.2, 1e-6);
  EXPECT_NEAR(s.scan.T_vehicle_sensor.y_m, 0.0, 1e-6);
  EXPECT_NEAR(s.scan.T_vehicle_sensor.yaw_rad, 0.0, 1e-9);
  // Composition gives the logged laser pose back.
  const Pose2 T_world_sensor = s.scan.T_world_vehicle * s.scan.T_vehicle_sensor;
  EXPECT_NEAR(T_world_sensor.x_m, 1.0, 1e-6);
  EXPECT_NEAR(T_world_sensor.y_m, 2.2, 1e-6);
  // Its maximum_range is the no-return threshold.
  EXPECT_EQ(s.scan.max_range_m, static_cast<double>(static_cast<float>(81.9)));
  EXPECT_EQ(s.no_return_count, 1);
  EXPECT_EQ(s.scan.ranges_m[2], static_cast<float>(s.scan.max_range_m));
  EXPECT_EQ(s.recorded_stamp_s, 100.25);
  EXPECT_EQ(s.stamp_source, StampSource::kRecorded);
}

// Every reading is < max_range_m or exactly max_range_m (no return).
void ExpectNoReturnInvariant(const CarmenScan& s) {
  int at_max = 0;
  for (float r : s.scan.ranges_m) {
    EXPECT_LE(static_cast<double>(r), s.scan.max_range_m);
    at_max += static_cast<double>(r) >= s.scan.max_range_m ? 1 : 0;
  }
  EXPECT_EQ(at_max, s.no_return_count);
}

TEST(CarmenLogReader, RobotLaser1WithoutMaximumRangeUsesTheRule) {
  const auto scans = ReadText(RobotLaser("3 1.0 50.0 81.9", "0", "0 0 0", "0 0 0", "0") + "\n");
  ASSERT_EQ(scans.size(), 1u);
  // Known codes: 50.0 (ACES) and 81.9 (SICK overflow); the larger becomes max_range_m.
  EXPECT_EQ(scans[0].no_return_count, 2);
  EXPECT_EQ(scans[0].scan.max_range_m, static_cast<double>(static_cast<float>(81.9)));
  EXPECT_EQ(scans[0].scan.ranges_m[1], static_cast<float>(81.9));
  ExpectNoReturnInvariant(scans[0]);
}

TEST(CarmenLogReader, KnownNoReturnCodes) {
  struct Case {
    const char* code;
    double expected_max;
  } cases[] = {{"81.91", 81.91}, {"81.83", 81.83}, {"50.0", 50.0}, {"51.16", 51.16}, {"51.05", 51.05}, {"51.1", 51.1}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.code);
    const auto scans = ReadText(Flaser({"1.25", c.code, "49.9", c.code}) + "\n");
    ASSERT_EQ(scans.size(), 1u);
    const CarmenScan& s = scans[0];
    EXPECT_EQ(s.scan.max_range_m, static_cast<double>(static_cast<float>(c.expected_max)));
    EXPECT_EQ(s.no_return_count, 2);
    EXPECT_EQ(s.scan.ranges_m[1], static_cast<float>(s.scan.max_range_m));
    EXPECT_EQ(s.scan.ranges_m[3], static_cast<float>(s.scan.max_range_m));
    EXPECT_LT(s.scan.ranges_m[2], s.scan.max_range_m);
    EXPECT_FLOAT_EQ(s.scan.ranges_m[0], 1.25f);
    ExpectNoReturnInvariant(s);
  }
}

TEST(CarmenLogReader, NearCodesAreRealReturns) {
  // 50.01 is not the ACES code, 81.79 is below the SICK overflow, 50.9 below the 51 m band.
  const auto scans = ReadText(Flaser({"50.01", "81.79", "50.9", "51.3"}) + "\n");
  ASSERT_EQ(scans.size(), 1u);
  EXPECT_EQ(scans[0].no_return_count, 0);
  EXPECT_EQ(scans[0].scan.max_range_m, static_cast<double>(static_cast<float>(kCarmenDefaultMaxRangeM)));
  ExpectNoReturnInvariant(scans[0]);
}

TEST(CarmenLogReader, LogCodeCarriesToScansWithoutNoReturn) {
  const auto scans =
      ReadText(Flaser({"1", "2"}, "1") + "\n" + Flaser({"1", "50.0"}, "2") + "\n" + Flaser({"1", "2"}, "3") + "\n");
  ASSERT_EQ(scans.size(), 3u);
  EXPECT_EQ(scans[0].scan.max_range_m, static_cast<double>(static_cast<float>(81.91)));
  EXPECT_EQ(scans[1].scan.max_range_m, 50.0);
  EXPECT_EQ(scans[2].scan.max_range_m, 50.0);
}

TEST(CarmenLogReader, MaxRangeStaysAboveRealReturns) {
  // A real 60 m return with the ACES code in the same scan: the invariant wins.
  const auto scans = ReadText(Flaser({"60", "50.0", "1"}) + "\n");
  ASSERT_EQ(scans.size(), 1u);
  EXPECT_GT(scans[0].scan.max_range_m, 60.0);
  EXPECT_LT(scans[0].scan.max_range_m, 60.0001);
  EXPECT_EQ(scans[0].no_return_count, 1);
  ExpectNoReturnInvariant(scans[0]);
}

TEST(CarmenLogReader, AtOrAboveRule) {
  CarmenReaderOptions o;
  o.no_return_rule = NoReturnRule::kAtOrAbove;
  o.no_return_at_or_above_m = 30.0;
  const auto scans = ReadText(Flaser({"29.99", "30", "81.91", "50.0"}) + "\n", o);
  ASSERT_EQ(scans.size(), 1u);
  const CarmenScan& s = scans[0];
  EXPECT_EQ(s.scan.max_range_m, 30.0);
  EXPECT_EQ(s.no_return_count, 3);
  EXPECT_EQ(s.scan.ranges_m[3], 30.0f);
  EXPECT_FLOAT_EQ(s.scan.ranges_m[0], 29.99f);
  ExpectNoReturnInvariant(s);
}

// A log of `scans` FLASER lines: beam 0 varies, beam 1 is `code` in every scan.
std::string CodeInEveryScan(int scans, const std::string& code) {
  std::string text;
  for (int i = 0; i < scans; ++i)
    text += Flaser({std::to_string(1.0 + 0.01 * i).substr(0, 4), code, "2.5"}, std::to_string(10 + i) + ".5") + "\n";
  return text;
}

TEST(CarmenLogReader, DetectsTheLogsNoReturnCode) {
  TempLog log(CodeInEveryScan(10, "65.535"), Compression::kPlain);
  CarmenLogReader reader = OpenOrDie(log.path());
  ASSERT_TRUE(reader.detectedNoReturnCode().has_value());
  EXPECT_EQ(*reader.detectedNoReturnCode(), 65.535);
  const auto scans = ReadAll(reader);
  ASSERT_EQ(scans.size(), 10u);
  for (const CarmenScan& s : scans) {
    EXPECT_EQ(s.no_return_count, 1);
    ExpectNoReturnInvariant(s);
  }
  EXPECT_EQ(reader.stats().no_return_sentinel, 10);
}

TEST(CarmenLogReader, DetectionNeedsManyScansInItsWindowAndCanBeTurnedOff) {
  // Below kCarmenSentinelMinScans scans: not many.
  EXPECT_EQ(ReadText(CodeInEveryScan(static_cast<int>(kCarmenSentinelMinScans) - 1, "65.535"))[0].no_return_count, 0);
  CarmenReaderOptions off;
  off.no_return_detect_scans = 0;
  EXPECT_EQ(ReadText(CodeInEveryScan(10, "65.535"), off)[0].no_return_count, 0);
  // The code first appears after the window: not detected (the rule reads the window only).
  CarmenReaderOptions window;
  window.no_return_detect_scans = 5;
  std::string text;
  for (int i = 0; i < 5; ++i)
    text += Flaser({"1.0", "2.0", std::to_string(3.0 + 0.01 * i).substr(0, 4)}, std::to_string(i + 1) + ".5") + "\n";
  const auto scans = ReadText(text + CodeInEveryScan(10, "65.535"), window);
  ASSERT_EQ(scans.size(), 15u);
  EXPECT_EQ(scans[14].no_return_count, 0);
  // A known code is the known rule's: nothing is counted as detected.
  TempLog known(CodeInEveryScan(10, "81.91"), Compression::kPlain);
  CarmenLogReader reader = OpenOrDie(known.path());
  EXPECT_FALSE(reader.detectedNoReturnCode().has_value());
}

TEST(CarmenLogReader, DetectionReadsAtMostItsByteWindow) {
  // The same scans behind a long first line: detected while the window reaches past
  // them, not when it ends inside the long line (which a whole-file detection would
  // read to its end before the replay starts).
  const std::string text = std::string(100000, 'x') + "\n" + CodeInEveryScan(10, "65.535");
  CarmenReaderOptions wide;
  wide.no_return_detect_max_bytes = 1 << 20;
  TempLog log(text, Compression::kGzip);
  EXPECT_TRUE(OpenOrDie(log.path(), wide).detectedNoReturnCode().has_value());
  CarmenReaderOptions narrow;
  narrow.no_return_detect_max_bytes = 50000;
  CarmenLogReader reader = OpenOrDie(log.path(), narrow);
  EXPECT_FALSE(reader.detectedNoReturnCode().has_value());
  // The window bounds the detection only: the replay reads every scan.
  EXPECT_EQ(ReadAll(reader).size(), 10u);
}

// --- Reader: stamps -------------------------------------------------------------------

TEST(CarmenLogReader, RecordedStampsAreKept) {
  const auto scans = ReadText(Flaser({"1", "1"}, "32.9068") + "\n" + Flaser({"1", "1"}, "2683.8") + "\n");
  ASSERT_EQ(scans.size(), 2u);
  EXPECT_EQ(scans[0].stamp_source, StampSource::kRecorded);
  EXPECT_DOUBLE_EQ(scans[0].scan.stamp_s, 32.9068);
  EXPECT_EQ(scans[1].stamp_source, StampSource::kRecorded);
  EXPECT_DOUBLE_EQ(scans[1].scan.stamp_s, 2683.8);
}

TEST(CarmenLogReader, ZeroStampsAreSynthesised) {
  CarmenStats stats;
  const auto scans = ReadText(
      Flaser({"1", "1"}, "0") + "\n" + Flaser({"1", "1"}, "0") + "\n" + Flaser({"1", "1"}, "0") + "\n", {}, &stats);
  ASSERT_EQ(scans.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(scans[i].stamp_source, StampSource::kSynthesised);
    EXPECT_NEAR(scans[i].scan.stamp_s, 0.2 * static_cast<double>(i), 1e-12);
    EXPECT_EQ(scans[i].recorded_stamp_s, 0.0);
  }
  EXPECT_EQ(stats.stamps_synthesised, 3);
}

TEST(CarmenLogReader, LowPrecisionStampsAreSynthesised) {
  CarmenReaderOptions o;
  o.nominal_scan_period_s = 0.5;
  const auto scans = ReadText(Flaser({"1", "1"}, "1.13486e+09") + "\n" + Flaser({"1", "1"}, "1.13486e+09") + "\n" +
                                  Flaser({"1", "1"}, "1.13487e+09") + "\n",
                              o);
  ASSERT_EQ(scans.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(scans[i].stamp_source, StampSource::kSynthesised);
    EXPECT_NEAR(scans[i].scan.stamp_s, 0.5 * static_cast<double>(i), 1e-12);
  }
  EXPECT_DOUBLE_EQ(scans[2].recorded_stamp_s, 1.13487e9);
}

TEST(CarmenLogReader, NegativeAndBackwardStampsAreSynthesised) {
  const auto scans = ReadText(Flaser({"1", "1"}, "-0.445999") + "\n" + Flaser({"1", "1"}, "940.654") + "\n" +
                              Flaser({"1", "1"}, "940.54") + "\n" + Flaser({"1", "1"}, "940.654") + "\n" +
                              Flaser({"1", "1"}, "941.3") + "\n");
  ASSERT_EQ(scans.size(), 5u);
  EXPECT_EQ(scans[0].stamp_source, StampSource::kSynthesised);
  EXPECT_EQ(scans[0].scan.stamp_s, 0.0);
  EXPECT_EQ(scans[1].stamp_source, StampSource::kRecorded);
  EXPECT_EQ(scans[2].stamp_source, StampSource::kSynthesised);  // went backwards
  EXPECT_NEAR(scans[2].scan.stamp_s, 940.854, 1e-9);
  EXPECT_EQ(scans[3].stamp_source, StampSource::kSynthesised);  // repeats: not an increase
  EXPECT_NEAR(scans[3].scan.stamp_s, 941.054, 1e-9);
  EXPECT_EQ(scans[4].stamp_source, StampSource::kRecorded);
  EXPECT_DOUBLE_EQ(scans[4].scan.stamp_s, 941.3);
  for (size_t i = 1; i < scans.size(); ++i) EXPECT_GT(scans[i].scan.stamp_s, scans[i - 1].scan.stamp_s);
}

// --- Reader: files, errors, counters --------------------------------------------------

// Line numbers below count the "# header" line that the test puts in front.
const std::string kMixedLog = std::string("PARAM robot_frontlaser_offset 0.0 nohost 0\n") +
                              "ODOM 0 0 0 0 0 0 0.000246 pippo 0.000246\n" + Flaser({"1", "2", "3"}, "1.5") +
                              "\n" +                                                   // line 4
                              "NEFF 15\n" + "FLASER 361 1 2 3\n" +                     // line 6: truncated
                              "TRUEPOS 1 2 3 0.1 h 0.1\n" + "\n" + "garbage here\n" +  // line 9
                              Flaser({"1", "nan", "3"}, "1.7") + "\n" +                // line 10
                              Flaser({"4", "5", "6"}, "1.9");                          // line 11, no '\n'

TEST(CarmenLogReader, KeepsGoingAfterBadLinesAndCounts) {
  for (Compression c : {Compression::kPlain, Compression::kGzip}) {
    SCOPED_TRACE(c == Compression::kGzip ? "gzip" : "plain");
    TempLog log("# header\n" + kMixedLog, c);
    CarmenLogReader reader = OpenOrDie(log.path());
    const auto scans = ReadAll(reader);
    ASSERT_EQ(scans.size(), 2u);
    EXPECT_EQ(scans[0].line_number, 4);
    EXPECT_EQ(scans[1].line_number, 11);
    EXPECT_FLOAT_EQ(scans[1].scan.ranges_m[2], 6.0f);
    const CarmenStats& s = reader.stats();
    EXPECT_EQ(s.lines, 11);
    EXPECT_EQ(s.comments, 1);
    EXPECT_EQ(s.blank, 1);
    EXPECT_EQ(s.params, 1);
    EXPECT_EQ(s.odom, 1);
    EXPECT_EQ(s.neff, 1);
    EXPECT_EQ(s.scans, 2);
    EXPECT_EQ(s.skipped_unknown, 1);
    EXPECT_EQ(s.malformed, 3);
    EXPECT_EQ(s.stamps_synthesised, 0);
    ASSERT_EQ(reader.errors().size(), 3u);
    EXPECT_EQ(reader.errors()[0].line_number, 6);
    EXPECT_EQ(reader.errors()[0].error.message.rfind("line 6: FLASER declares 361 ranges but 3 fields follow", 0), 0u)
        << reader.errors()[0].error.message;
    EXPECT_EQ(reader.errors()[1].line_number, 9);
    EXPECT_EQ(reader.errors()[1].error.kind, ErrorKind::kParse);
    EXPECT_EQ(reader.errors()[2].line_number, 10);
    EXPECT_NE(reader.errors()[2].error.message.find("line 10: FLASER range 1"), std::string::npos);
    EXPECT_FALSE(reader.readError().has_value());
    EXPECT_FALSE(reader.nextScan().has_value());  // stays at the end
  }
}

TEST(CarmenLogReader, MissingHeaderIsFine) {
  CarmenStats stats;
  const auto scans = ReadText(kMixedLog, {}, &stats);
  EXPECT_EQ(scans.size(), 2u);
  EXPECT_EQ(stats.comments, 0);
}

TEST(CarmenLogReader, KeepsFirstHundredErrorsButCountsAll) {
  std::string text;
  for (int i = 0; i < 250; ++i) text += "FLASER 3 1 1\n";
  text += Flaser({"1", "1"}) + "\n";
  CarmenStats stats;
  std::vector<CarmenLineError> errors;
  const auto scans = ReadText(text, {}, &stats, &errors);
  EXPECT_EQ(scans.size(), 1u);
  EXPECT_EQ(stats.malformed, 250);
  ASSERT_EQ(errors.size(), CarmenLogReader::kMaxKeptErrors);
  EXPECT_EQ(errors.front().line_number, 1);
  EXPECT_EQ(errors.back().line_number, 100);
}

TEST(CarmenLogReader, OverlongLineIsMalformedNotFatal) {
  CarmenReaderOptions o;
  o.max_line_bytes = 4096;
  const std::string text = FlaserN(361) + "\n" + FlaserN(2000) + "\n" + FlaserN(180) + "\n";
  ASSERT_GT(FlaserN(2000).size(), 4096u);
  CarmenStats stats;
  std::vector<CarmenLineError> errors;
  const auto scans = ReadText(text, o, &stats, &errors);
  ASSERT_EQ(scans.size(), 2u);
  EXPECT_EQ(scans[1].line_number, 3);
  EXPECT_EQ(stats.lines, 3);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].error.message, "line 2: longer than 4096 bytes");
  EXPECT_EQ(errors[0].error.kind, ErrorKind::kOutOfRange);
}

TEST(CarmenLogReader, LinesLongerThanTheReadChunk) {
  // 65535 beams is ~260 KB of text: spans several internal reads.
  const auto scans = ReadText(FlaserN(65535, "2.25") + "\n" + FlaserN(180) + "\n");
  ASSERT_EQ(scans.size(), 2u);
  EXPECT_EQ(scans[0].scan.ranges_m.size(), 65535u);
  EXPECT_FLOAT_EQ(scans[0].scan.ranges_m.back(), 2.25f);
}

TEST(CarmenLogReader, MissingFileIsIoErrorNamingPath) {
  const std::string path = (fs::path(::testing::TempDir()) / "no_such_dir" / "absent.log.gz").string();
  auto r = CarmenLogReader::Open(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kIo);
  EXPECT_NE(r.error().message.find(path), std::string::npos) << r.error().message;
}

TEST(CarmenLogReader, DirectoryIsIoError) {
  auto r = CarmenLogReader::Open(::testing::TempDir());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kIo);
}

TEST(CarmenLogReader, TruncatedGzipReportsReadError) {
  std::string text;
  for (int i = 0; i < 2000; ++i) text += FlaserN(180, "1.5", std::to_string(i + 1) + ".5") + "\n";
  TempLog full(text, Compression::kGzip);
  std::string bytes;
  {
    std::ifstream in(full.path(), std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    bytes = ss.str();
  }
  ASSERT_GT(bytes.size(), 1000u);
  const std::string cut_path = full.path() + ".cut.gz";
  std::ofstream(cut_path, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  auto opened = CarmenLogReader::Open(cut_path);
  ASSERT_TRUE(opened.ok()) << opened.error().message;
  CarmenLogReader reader = std::move(opened).value();
  const auto scans = ReadAll(reader);
  EXPECT_GT(scans.size(), 0u);
  EXPECT_LT(scans.size(), 2000u);
  ASSERT_TRUE(reader.readError().has_value());
  EXPECT_EQ(reader.readError()->kind, ErrorKind::kIo);
  EXPECT_NE(reader.readError()->message.find(cut_path), std::string::npos);
  std::error_code ec;
  fs::remove(cut_path, ec);
}

TEST(CarmenLogReader, EmptyFileHasNoScans) {
  CarmenStats stats;
  EXPECT_TRUE(ReadText("", {}, &stats).empty());
  EXPECT_EQ(stats.lines, 0);
}

TEST(CarmenLogReader, IsMovable) {
  TempLog log(FlaserN(180) + "\n" + FlaserN(180, "1.5", "11") + "\n", Compression::kGzip);
  CarmenLogReader a = OpenOrDie(log.path());
  ASSERT_TRUE(a.nextScan().has_value());
  CarmenLogReader b = std::move(a);
  auto second = b.nextScan();
  ASSERT_TRUE(second.has_value());
  EXPECT_EQ(second->line_number, 2);
  EXPECT_FALSE(b.nextScan().has_value());
}

}  // namespace
}  // namespace tessera
