#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "components/CarmenLogReader.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

// --- Helpers ---------------------------------------------------------------------------

std::string Join(const std::vector<std::string>& parts) {
  std::string out;
  for (const auto& p : parts) {
    if (!out.empty()) out += ' ';
    out += p;
  }
  return out;
}

std::string Repeat(const std::string& token, int n) {
  std::vector<std::string> parts(static_cast<size_t>(n), token);
  return Join(parts);
}

// A FLASER line with `n` copies of `range` (or the given ranges) and pose/stamps.
std::string Flaser(const std::vector<std::string>& ranges, const std::string& stamp = "10.5",
                   const std::string& pose = "1 2 0.5") {
  return "FLASER " + std::to_string(ranges.size()) + " " + Join(ranges) + " " + pose + " " + pose + " " + stamp +
         " pippo " + stamp;
}
std::string FlaserN(int n, const std::string& range = "1.5", const std::string& stamp = "10.5") {
  return "FLASER " + std::to_string(n) + " " + Repeat(range, n) + " 1 2 0.5 1 2 0.5 " + stamp + " pippo " + stamp;
}

std::string RobotLaser(const std::string& ranges_with_count, const std::string& remissions_with_count,
                       const std::string& laser_pose, const std::string& robot_pose,
                       const std::string& max_range = "81.9", const std::string& stamp = "100.25") {
  return "ROBOTLASER1 0 -1.5707963 3.1415926 0.0174533 " + max_range + " 0.01 0 " + ranges_with_count + " " +
         remissions_with_count + " " + laser_pose + " " + robot_pose + " 0.1 0.2 0.3 0.4 0.5 " + stamp + " host " +
         stamp;
}

Expected<CarmenLine> Parse(const std::string& line, int64_t number = 17) {
  return ParseCarmenLine(line, CarmenParseContext{number});
}

// By value: the Expected is usually a temporary.
template <class T>
T As(const Expected<CarmenLine>& parsed) {
  EXPECT_TRUE(parsed.ok()) << (parsed.ok() ? "" : parsed.error().message);
  if (!parsed.ok()) return T{};
  const T* p = std::get_if<T>(&*parsed);
  EXPECT_NE(p, nullptr) << "wrong record type, index " << parsed->index();
  return p != nullptr ? *p : T{};
}

// Parse must fail, with the line number and every `needle` in the message.
void ExpectError(const std::string& line, ErrorKind kind, const std::vector<std::string>& needles) {
  const auto parsed = Parse(line, 17);
  ASSERT_FALSE(parsed.ok()) << "accepted: " << line.substr(0, 200);
  EXPECT_EQ(parsed.error().kind, kind) << parsed.error().message;
  EXPECT_EQ(parsed.error().message.rfind("line 17: ", 0), 0u) << parsed.error().message;
  for (const auto& n : needles)
    EXPECT_NE(parsed.error().message.find(n), std::string::npos) << "'" << n << "' not in: " << parsed.error().message;
}

enum class Compression { kPlain, kGzip };

class TempLog {
 public:
  TempLog(const std::string& text, Compression compression) {
    static int counter = 0;
    path_ =
        (fs::path(::testing::TempDir()) / ("carmen_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) +
                                           (compression == Compression::kGzip ? ".log.gz" : ".log")))
            .string();
    if (compression == Compression::kGzip) {
      gzFile f = gzopen(path_.c_str(), "wb");
      EXPECT_NE(f, nullptr);
      if (f != nullptr) {
        EXPECT_EQ(gzwrite(f, text.data(), static_cast<unsigned>(text.size())), static_cast<int>(text.size()));
        gzclose(f);
      }
    } else {
      std::ofstream(path_, std::ios::binary) << text;
    }
  }
  ~TempLog() {
    std::error_code ec;
    fs::remove(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

CarmenLogReader OpenOrDie(const std::string& path, CarmenReaderOptions options = {}) {
  auto r = CarmenLogReader::Open(path, options);
  if (!r.ok()) ADD_FAILURE() << r.error().message;
  return std::move(r).value();
}

std::vector<CarmenScan> ReadAll(CarmenLogReader& reader) {
  std::vector<CarmenScan> out;
  while (auto s = reader.nextScan()) out.push_back(std::move(*s));
  return out;
}

std::vector<CarmenScan> ReadText(const std::string& text, CarmenReaderOptions options = {},
                                 CarmenStats* stats = nullptr, std::vector<CarmenLineError>* errors = nullptr) {
  TempLog log(text, Compression::kPlain);
  CarmenLogReader reader = OpenOrDie(log.path(), options);
  auto scans = ReadAll(reader);
  if (stats != nullptr) *stats = reader.stats();
  if (errors != nullptr) *errors = reader.errors();
  EXPECT_FALSE(reader.readError().has_value());
  return scans;
}

constexpr double kDeg = M_PI / 180.0;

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
}

TEST(CarmenLogReader, OpenRejectsInvalidOptions) {
  TempLog log("", Compression::kPlain);
  CarmenReaderOptions o;
  o.nominal_scan_period_s = -1.0;
  auto r = CarmenLogReader::Open(log.path(), o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kInvalidArgument);
}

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

// --- Real logs (shared/data, README §1) ------------------------------------------------

struct RealLog {
  const char* path;
  int64_t scans;
  int beams;
  int64_t odom;
  int64_t params;
  double no_return_code_m;  // max_range_m of scans that have a no-return reading
  int64_t synthesised;      // -1: all
};

class RealCarmenLog : public ::testing::TestWithParam<RealLog> {};

TEST_P(RealCarmenLog, MatchesReadmeTable) {
  const RealLog& want = GetParam();
  const std::string path = std::string(TESSERA_DATA_DIR) + "/" + want.path;
  if (!fs::exists(path)) GTEST_SKIP() << "needs " << path;
  CarmenLogReader reader = OpenOrDie(path);
  int64_t scans = 0, synthesised = 0;
  double previous_stamp = -1.0;
  bool code_seen = false;
  while (auto s = reader.nextScan()) {
    ++scans;
    ASSERT_EQ(s->scan.geometry.beam_count, want.beams) << "line " << s->line_number;
    ASSERT_EQ(s->scan.ranges_m.size(), static_cast<size_t>(want.beams));
    ASSERT_GT(s->scan.stamp_s, previous_stamp) << "line " << s->line_number;
    previous_stamp = s->scan.stamp_s;
    synthesised += s->stamp_source == StampSource::kSynthesised ? 1 : 0;
    if (s->no_return_count > 0) {
      code_seen = true;
      EXPECT_EQ(s->scan.max_range_m, static_cast<double>(static_cast<float>(want.no_return_code_m)))
          << "line " << s->line_number;
    }
    for (float r : s->scan.ranges_m) ASSERT_LE(static_cast<double>(r), s->scan.max_range_m);
  }
  EXPECT_TRUE(code_seen);
  const CarmenStats& st = reader.stats();
  EXPECT_EQ(scans, want.scans);
  EXPECT_EQ(st.scans, want.scans);
  EXPECT_EQ(st.odom, want.odom);
  EXPECT_EQ(st.params, want.params);
  EXPECT_EQ(st.neff, want.scans);
  EXPECT_EQ(st.malformed, 0) << (reader.errors().empty() ? "" : reader.errors()[0].error.message);
  EXPECT_EQ(st.skipped_unknown, 0);
  EXPECT_FALSE(reader.readError().has_value());
  EXPECT_EQ(synthesised, want.synthesised < 0 ? want.scans : want.synthesised);
  EXPECT_EQ(st.stamps_synthesised, synthesised);
}

// Scans, beams, ODOM and PARAM counts from the README table. Synthesised stamps: intel has
// four stamps that step backwards; csail, belgioioso, fr-campus and Infinite Corridor have
// no usable stamps at all. The no-return code is the largest of the scan, so logs that mix
// 81.83 and 81.91 (fr-campus, fr101) or the 51 m band (Edmonton, Infinite Corridor) show
// the larger value only where it occurs: those are checked with the code most scans have.
INSTANTIATE_TEST_SUITE_P(
    SharedData, RealCarmenLog,
    ::testing::Values(RealLog{"intel-lab/intel-corrected.log.gz", 910, 180, 14541, 2, 81.83, 4},
                      RealLog{"mit-csail/csail-corrected.log.gz", 406, 361, 2394, 119, 81.91, -1},
                      RealLog{"fr079/freiburg-079-corrected.log.gz", 4791, 360, 9725, 187, 81.91, 0},
                      RealLog{"aces/aces-corrected.log.gz", 440, 180, 7814, 4, 50.0, 0},
                      RealLog{"belgioioso/belgioioso-corrected.log.gz", 395, 361, 4442, 171, 81.91, -1}),
    [](const auto& info) {
      std::string name = info.param.path;
      name = name.substr(0, name.find('/'));
      for (char& c : name)
        if (c == '-') c = '_';
      return name;
    });

// Logs whose scans carry more than one code: check counts and the invariant only.
struct RealLogCounts {
  const char* path;
  int64_t scans;
  int beams;
  int64_t odom;
  int64_t params;
  int64_t synthesised;  // -1: all
};

class RealCarmenLogCounts : public ::testing::TestWithParam<RealLogCounts> {};

TEST_P(RealCarmenLogCounts, MatchesReadmeTable) {
  const RealLogCounts& want = GetParam();
  const std::string path = std::string(TESSERA_DATA_DIR) + "/" + want.path;
  if (!fs::exists(path)) GTEST_SKIP() << "needs " << path;
  CarmenLogReader reader = OpenOrDie(path);
  int64_t scans = 0, synthesised = 0, no_return = 0;
  double previous_stamp = -1.0;
  while (auto s = reader.nextScan()) {
    ++scans;
    ASSERT_EQ(s->scan.geometry.beam_count, want.beams) << "line " << s->line_number;
    ASSERT_GT(s->scan.stamp_s, previous_stamp) << "line " << s->line_number;
    previous_stamp = s->scan.stamp_s;
    synthesised += s->stamp_source == StampSource::kSynthesised ? 1 : 0;
    no_return += s->no_return_count;
    int at_max = 0;
    for (float r : s->scan.ranges_m) {
      ASSERT_LE(static_cast<double>(r), s->scan.max_range_m);
      at_max += static_cast<double>(r) >= s->scan.max_range_m ? 1 : 0;
    }
    ASSERT_EQ(at_max, s->no_return_count) << "line " << s->line_number;
  }
  EXPECT_GT(no_return, 0);
  const CarmenStats& st = reader.stats();
  EXPECT_EQ(scans, want.scans);
  EXPECT_EQ(st.odom, want.odom);
  EXPECT_EQ(st.params, want.params);
  EXPECT_EQ(st.malformed, 0) << (reader.errors().empty() ? "" : reader.errors()[0].error.message);
  EXPECT_EQ(synthesised, want.synthesised < 0 ? want.scans : want.synthesised);
}

INSTANTIATE_TEST_SUITE_P(SharedData, RealCarmenLogCounts,
                         ::testing::Values(RealLogCounts{"fr-campus/freiburg-campus-corrected.log.gz", 2008, 360, 17691,
                                                         245, -1},
                                           RealLogCounts{"fr101/freiburg-101-corrected.log.gz", 292, 360, 4569, 168, 0},
                                           RealLogCounts{"mit-infinite-corridor/infinite-corridor-corrected.log.gz",
                                                         1941, 180, 18191, 0, -1},
                                           RealLogCounts{"fhw/fhw-corrected.log.gz", 488, 180, 13935, 3, 0},
                                           RealLogCounts{"edmonton/edmonton-corrected.log.gz", 340, 180, 6351, 21, 0}),
                         [](const auto& info) {
                           std::string name = info.param.path;
                           name = name.substr(0, name.find('/'));
                           for (char& c : name)
                             if (c == '-') c = '_';
                           return name;
                         });

TEST(RealCarmenLogDetail, FrCampusStampsAreAllSynthesisedFromZero) {
  const std::string path = std::string(TESSERA_DATA_DIR) + "/fr-campus/freiburg-campus-corrected.log.gz";
  if (!fs::exists(path)) GTEST_SKIP() << "needs " << path;
  CarmenLogReader reader = OpenOrDie(path);
  auto first = reader.nextScan();
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(first->scan.stamp_s, 0.0);
  EXPECT_EQ(first->recorded_stamp_s, 0.0);
  EXPECT_DOUBLE_EQ(first->scan.T_vehicle_sensor.x_m, -0.04);  // Freiburg robots' laser offset
  auto second = reader.nextScan();
  ASSERT_TRUE(second.has_value());
  EXPECT_NEAR(second->scan.stamp_s, 0.2, 1e-12);
}

TEST(RealCarmenLogDetail, IntelFirstScan) {
  const std::string path = std::string(TESSERA_DATA_DIR) + "/intel-lab/intel-corrected.log.gz";
  if (!fs::exists(path)) GTEST_SKIP() << "needs " << path;
  CarmenLogReader reader = OpenOrDie(path);
  auto s = reader.nextScan();
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->stamp_source, StampSource::kRecorded);
  EXPECT_DOUBLE_EQ(s->scan.stamp_s, 32.9068);
  EXPECT_DOUBLE_EQ(s->scan.T_world_vehicle.x_m, 0.600266);
  EXPECT_DOUBLE_EQ(s->scan.T_world_vehicle.yaw_rad, -0.354665);
  EXPECT_DOUBLE_EQ(s->scan.T_vehicle_sensor.x_m, 0.0);
  EXPECT_FLOAT_EQ(s->scan.ranges_m[0], 1.09f);
}

}  // namespace
}  // namespace tessera
