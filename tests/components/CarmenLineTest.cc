// ParseCarmenLine (components/CarmenLine.h): each record type, then malformed input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "components/CarmenLogReader.h"
#include "components/CarmenTestSupport.h"

namespace tessera {
namespace {

using namespace carmen_test;  // NOLINT(google-build-using-namespace): test helpers

// --- Line parser: each record type -------------------------------------------------------

TEST(ParseCarmenLine, CommentAndBlank) {
  EXPECT_EQ(As<CarmenComment>(Parse("# message formats defined: PARAM SYNC ODOM FLASER")).text,
            " message formats defined: PARAM SYNC ODOM FLASER");
  EXPECT_EQ(As<CarmenComment>(Parse("  ## indented")).text, "# indented");
  EXPECT_EQ(As<CarmenComment>(Parse("#PARAM simulator_num_readings 181 nohost 0")).text,
            "PARAM simulator_num_readings 181 nohost 0");
  As<CarmenBlank>(Parse(""));
  As<CarmenBlank>(Parse(" \t\r"));
}

TEST(ParseCarmenLine, ParamInAllThreeShapes) {
  const auto& a =
      As<CarmenParam>(Parse("PARAM robot_frontlaser_offset -0.04 1071078718.462495 merci 1071078718.462494"));
  EXPECT_EQ(a.name, "robot_frontlaser_offset");
  EXPECT_EQ(a.value, "-0.04");
  EXPECT_EQ(As<CarmenParam>(Parse("PARAM robot_rearlaser_offset 0.0 nohost 0")).value, "0.0");
  EXPECT_EQ(As<CarmenParam>(Parse("PARAM laser_front_laser_type LMS")).value, "LMS");
  ExpectError("PARAM lonely", ErrorKind::kInconsistent, {"PARAM", "got 1 fields"});
  ExpectError("PARAM a b c d e f", ErrorKind::kInconsistent, {"got 6 fields"});
  ExpectError("PARAM robot_frontlaser_offset abc nohost 0", ErrorKind::kParse, {"robot_frontlaser_offset", "'abc'"});
  ExpectError("PARAM a b 12 host x", ErrorKind::kParse, {"logger_timestamp", "'x'"});
}

TEST(ParseCarmenLine, Odom) {
  const auto& o = As<CarmenOdom>(Parse("ODOM 0.098412 6.5e-05 -0.5 0.1 0.2 0.3 0.000246 pippo 0.000246"));
  EXPECT_DOUBLE_EQ(o.pose.x_m, 0.098412);
  EXPECT_DOUBLE_EQ(o.pose.y_m, 6.5e-05);
  EXPECT_DOUBLE_EQ(o.pose.yaw_rad, -0.5);
  EXPECT_DOUBLE_EQ(o.tv_mps, 0.1);
  EXPECT_DOUBLE_EQ(o.rv_radps, 0.2);
  EXPECT_DOUBLE_EQ(o.accel_mps2, 0.3);
  EXPECT_DOUBLE_EQ(o.ipc_stamp.value_s, 0.000246);
  ExpectError("ODOM 0 0 0 0 0 0 0 pippo", ErrorKind::kInconsistent, {"ODOM", "got 8 fields"});
  ExpectError("ODOM 0 0 0 0 0 0 0 pippo 0 extra", ErrorKind::kInconsistent, {"got 10 fields"});
  ExpectError("ODOM 0 nan 0 0 0 0 0 pippo 0", ErrorKind::kOutOfRange, {"pose y", "not finite"});
}

TEST(ParseCarmenLine, Neff) {
  EXPECT_DOUBLE_EQ(As<CarmenNeff>(Parse("NEFF 15")).value, 15.0);
  EXPECT_DOUBLE_EQ(As<CarmenNeff>(Parse("NEFF 27.6666 0 pippo 0")).value, 27.6666);
  ExpectError("NEFF", ErrorKind::kInconsistent, {"NEFF"});
  ExpectError("NEFF 1 2", ErrorKind::kInconsistent, {"got 2 fields"});
  ExpectError("NEFF many", ErrorKind::kParse, {"'many'"});
}

TEST(ParseCarmenLine, UnknownRecordsAreNotErrors) {
  for (const char* line : {"RLASER 180 1 2 3", "TRUEPOS 1 2 3 4 5 6 0.1 h 0.1", "SYNC a b", "RAWLASER1 x"})
    EXPECT_FALSE(As<CarmenUnknown>(Parse(line)).type.empty()) << line;
  EXPECT_EQ(As<CarmenUnknown>(Parse("TRUEPOS 1 2")).type, "TRUEPOS");
}

TEST(ParseCarmenLine, Flaser) {
  const auto& f = As<CarmenFlaser>(Parse(Flaser({"1.09", "1.08", "81.83", "0"}, "32.9068", "0.6 -0.03 -0.35")));
  ASSERT_EQ(f.ranges_m.size(), 4u);
  EXPECT_DOUBLE_EQ(f.ranges_m[0], 1.09);
  EXPECT_DOUBLE_EQ(f.ranges_m[2], 81.83);
  EXPECT_DOUBLE_EQ(f.ranges_m[3], 0.0);
  EXPECT_DOUBLE_EQ(f.robot_pose.x_m, 0.6);
  EXPECT_DOUBLE_EQ(f.robot_pose.y_m, -0.03);
  EXPECT_DOUBLE_EQ(f.robot_pose.yaw_rad, -0.35);
  EXPECT_DOUBLE_EQ(f.odom_pose.x_m, 0.6);
  EXPECT_DOUBLE_EQ(f.ipc_stamp.value_s, 32.9068);
  EXPECT_EQ(f.ipc_stamp.resolution_exp10, -4);
}

TEST(ParseCarmenLine, ToleratesCrLfTabsAndPlusSigns) {
  const auto& f = As<CarmenFlaser>(Parse("FLASER\t2 +1.5  2.5 1 2 0.5 1 2 0.5 10.5 pippo 10.5\r"));
  ASSERT_EQ(f.ranges_m.size(), 2u);
  EXPECT_DOUBLE_EQ(f.ranges_m[0], 1.5);
}

TEST(ParseCarmenLine, RobotLaser1) {
  const auto& r = As<CarmenRobotLaser>(Parse(RobotLaser("3 1.0 2.0 81.9", "2 0.5 0.6", "1.1 2.0 0.3", "1.0 2.0 0.3")));
  EXPECT_EQ(r.laser_type, 0);
  ASSERT_EQ(r.ranges_m.size(), 3u);
  EXPECT_DOUBLE_EQ(r.ranges_m[2], 81.9);
  ASSERT_EQ(r.remissions.size(), 2u);
  EXPECT_DOUBLE_EQ(r.remissions[1], 0.6);
  EXPECT_EQ(r.geometry.beam_count, 3);
  EXPECT_DOUBLE_EQ(r.geometry.first_angle_rad, -1.5707963);
  EXPECT_DOUBLE_EQ(r.geometry.angle_increment_rad, 0.0174533);
  EXPECT_DOUBLE_EQ(r.geometry.beam_aperture_rad, 0.0174533);
  EXPECT_DOUBLE_EQ(r.maximum_range_m, 81.9);
  EXPECT_DOUBLE_EQ(r.laser_pose.x_m, 1.1);
  EXPECT_DOUBLE_EQ(r.robot_pose.x_m, 1.0);
  EXPECT_DOUBLE_EQ(r.turn_axis_m, 0.5);
  EXPECT_DOUBLE_EQ(r.ipc_stamp.value_s, 100.25);
  // No remissions is the common case.
  EXPECT_TRUE(As<CarmenRobotLaser>(Parse(RobotLaser("2 1 1", "0", "0 0 0", "0 0 0"))).remissions.empty());
}

TEST(ParseCarmenLine, RobotLaser1Errors) {
  ExpectError(RobotLaser("5 1 2", "0", "0 0 0", "0 0 0"), ErrorKind::kInconsistent,
              {"ROBOTLASER1", "declares 5 ranges"});
  ExpectError(RobotLaser("2 1 2", "9 1", "0 0 0", "0 0 0"), ErrorKind::kInconsistent,
              {"declares 2 ranges and 9 remissions"});
  ExpectError(RobotLaser("2 1 2", "0", "0 0 0", "0 0 0") + " junk", ErrorKind::kInconsistent, {"(1 extra)"});
  ExpectError(RobotLaser("2 1 -2", "0", "0 0 0", "0 0 0"), ErrorKind::kOutOfRange, {"range 1", "negative"});
  ExpectError("ROBOTLASER1 0 -1.57 3.14 0 81.9 0.01 0 2 1 1 0 0 0 0 0 0 0 0 0 0 0 0 1 h 1", ErrorKind::kOutOfRange,
              {"geometry"});
  ExpectError("ROBOTLASER1 0 -1.57", ErrorKind::kInconsistent, {"ROBOTLASER1"});
}

// --- Line parser: malformed input ---------------------------------------------------

TEST(ParseCarmenLine, TruncatedFlaserNamesCountsAndLine) {
  // The brief's example: 361 declared, 12 fields present.
  ExpectError("FLASER 361 " + Repeat("1.0", 3) + " 1 2 0.5 1 2 0.5 10.5 pippo 10.5", ErrorKind::kInconsistent,
              {"line 17: FLASER declares 361 ranges but 12 fields follow"});
  ExpectError("FLASER", ErrorKind::kInconsistent, {"FLASER"});
  // Cut in the middle of the trailer.
  std::string line = FlaserN(180);
  ExpectError(line.substr(0, line.size() - 9), ErrorKind::kInconsistent, {"declares 180 ranges"});
}

TEST(ParseCarmenLine, TrailingGarbageIsRejected) {
  ExpectError(FlaserN(4) + " 7 8", ErrorKind::kInconsistent, {"2 extra field"});
  ExpectError(FlaserN(4) + "x", ErrorKind::kParse, {"logger_timestamp", "'10.5x'"});
  ExpectError("FLASER 2 1.0 1.0abc 1 2 0.5 1 2 0.5 10.5 pippo 10.5", ErrorKind::kParse, {"range 1", "'1.0abc'"});
}

TEST(ParseCarmenLine, BadRangesAreRejected) {
  ExpectError(Flaser({"1", "-0.5", "1"}), ErrorKind::kOutOfRange, {"range 1", "negative"});
  ExpectError(Flaser({"1", "nan", "1"}), ErrorKind::kOutOfRange, {"range 1", "not finite"});
  ExpectError(Flaser({"inf", "1", "1"}), ErrorKind::kOutOfRange, {"range 0", "not finite"});
  ExpectError(Flaser({"1", "1", "1e999"}), ErrorKind::kOutOfRange, {"range 2"});
  ExpectError(Flaser({"1", "", "1"}), ErrorKind::kInconsistent, {"declares 3 ranges"});
  ExpectError(Flaser({"1", "0x10", "1"}), ErrorKind::kParse, {"range 1", "'0x10'"});
}

TEST(ParseCarmenLine, HugeOrBadDeclaredCountsAllocateNothing) {
  ExpectError("FLASER 99999999999 1 2 3", ErrorKind::kOutOfRange, {"declares 99999999999 ranges"});
  ExpectError("FLASER 999999999999999999999999 1", ErrorKind::kOutOfRange, {"ranges count"});
  ExpectError("FLASER 65535 1 2 3", ErrorKind::kInconsistent, {"declares 65535 ranges but 3 fields follow"});
  ExpectError("FLASER -3 1 2 3", ErrorKind::kOutOfRange, {"declares -3 ranges"});
  ExpectError("FLASER 0 1 2 0.5 1 2 0.5 10.5 pippo 10.5", ErrorKind::kOutOfRange, {"declares 0 ranges"});
  ExpectError("FLASER 1.5 1 2", ErrorKind::kParse, {"'1.5'", "not an integer"});
  ExpectError(RobotLaser("2 1 2", "4294967296 1", "0 0 0", "0 0 0"), ErrorKind::kOutOfRange, {"remissions"});
}

TEST(ParseCarmenLine, GarbageIsMalformedNotUnknown) {
  ExpectError("12.5 3 4", ErrorKind::kParse, {"not a CARMEN record", "'12.5'"});
  ExpectError("flaser 2 1 1", ErrorKind::kParse, {"not a CARMEN record"});
  ExpectError(std::string("\x01\x02\xff garbage", 12), ErrorKind::kParse, {"\\x01\\x02\\xff"});
  ExpectError(std::string("FLASER 2 1\0 1 1 2 0.5 1 2 0.5 10.5 pippo 10.5", 45), ErrorKind::kParse, {"range 0"});
  ExpectError(Flaser({"1", "1"}, "10.5", "1 2 zz"), ErrorKind::kParse, {"pose theta", "'zz'"});
  // Quoted tokens are bounded.
  const auto parsed = Parse("X" + std::string(5000, 'y') + "! 1");
  ASSERT_FALSE(parsed.ok());
  EXPECT_LT(parsed.error().message.size(), 200u);
}

TEST(ParseCarmenLine, StampResolutionFollowsDigitsAndExponent) {
  auto res = [](const std::string& stamp) { return As<CarmenFlaser>(Parse(Flaser({"1", "1"}, stamp))).ipc_stamp; };
  EXPECT_EQ(res("1.13486e+09").resolution_exp10, 4);
  EXPECT_DOUBLE_EQ(res("1.13486e+09").value_s, 1.13486e9);
  EXPECT_EQ(res("4.29497e+09").resolution_exp10, 4);
  EXPECT_EQ(res("1134863807.736140").resolution_exp10, -6);
  EXPECT_EQ(res("32.9068").resolution_exp10, -4);
  // %g strips trailing zeros: "2683.8" was 2683.80, credited with 6 significant digits.
  EXPECT_EQ(res("2683.8").resolution_exp10, -2);
  EXPECT_EQ(res("180.03").resolution_exp10, -3);  // 180.030
  EXPECT_EQ(res("1061.5").resolution_exp10, -2);
  EXPECT_EQ(res("12345.6").resolution_exp10, -1);
  EXPECT_EQ(res("1134863807").resolution_exp10, 0);
  EXPECT_EQ(res("0.000246").resolution_exp10, -9);
  EXPECT_EQ(res("2.5E-3").resolution_exp10, -8);
}

}  // namespace
}  // namespace tessera
