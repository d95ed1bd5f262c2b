#pragma once
// One line of a CARMEN 2D laser log as a record, and ParseCarmenLine, the pure
// parser that turns one text line into one record or an Error naming the line and
// what is wrong. It never allocates more than the line's own size suggests, so it is
// safe on hostile input (tests/fuzz/fuzz_carmen_line.cc). CarmenLogReader
// (components/CarmenLogReader.h) keeps the state that spans lines.
#include <cstdint>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "components/LaserScan.h"
#include "core/Expected.h"
#include "core/Pose2.h"

namespace tessera {

// Largest beam count accepted; matches BeamGeometry::validate.
inline constexpr int64_t kCarmenMaxBeamCount = 65535;

// --- Records: one per line type --------------------------------------------------------

// A timestamp token with the resolution its text can be trusted to carry.
// resolution_exp10 = min(place of the last written digit, place of the leading digit - 5):
// writers print at least 6 significant digits (C's %g), and %g strips trailing zeros, so
// "2683.8" is credited with 0.01 s while "1.13486e+09" is 10^4 s.
struct CarmenStamp {
  double value_s = 0.0;
  int resolution_exp10 = 0;
};

struct CarmenComment {
  std::string_view text;  // after '#', points into the parsed line
};
struct CarmenBlank {};
struct CarmenParam {
  std::string name;
  std::string value;
};
struct CarmenOdom {
  Pose2 pose;  // corrected trajectory in these logs, not raw wheel odometry
  double tv_mps = 0.0;
  double rv_radps = 0.0;
  double accel_mps2 = 0.0;
  CarmenStamp ipc_stamp;
};
struct CarmenFlaser {
  std::vector<double> ranges_m;
  Pose2 robot_pose;  // T_world_vehicle (SLAM-corrected in these logs)
  Pose2 odom_pose;
  CarmenStamp ipc_stamp;
};
struct CarmenRobotLaser {
  int laser_type = 0;
  BeamGeometry geometry;
  double field_of_view_rad = 0.0;
  double maximum_range_m = 0.0;  // readings at or above are no return when > 0
  double accuracy_m = 0.0;
  int remission_mode = 0;
  std::vector<double> ranges_m;
  std::vector<double> remissions;
  Pose2 laser_pose;  // T_world_sensor
  Pose2 robot_pose;  // T_world_vehicle
  double laser_tv_mps = 0.0;
  double laser_rv_radps = 0.0;
  double forward_safety_dist_m = 0.0;
  double side_safety_dist_m = 0.0;
  double turn_axis_m = 0.0;
  CarmenStamp ipc_stamp;
};
struct CarmenNeff {
  double value = 0.0;  // GMapping's effective particle count after the previous scan
};
// A well-formed record type this reader does not use (RLASER, TRUEPOS, SYNC, ...).
struct CarmenUnknown {
  std::string_view type;  // points into the parsed line
};

using CarmenLine = std::variant<CarmenBlank, CarmenComment, CarmenParam, CarmenOdom, CarmenFlaser, CarmenRobotLaser,
                                CarmenNeff, CarmenUnknown>;

struct CarmenParseContext {
  int64_t line_number = 0;  // 1-based; every error message starts "line N: "
};

// Parses one line (without its '\n'). Pure: no state, no I/O. Errors: kParse (not a
// number, not a record), kInconsistent (field counts contradict the declared counts,
// trailing fields), kOutOfRange (negative/NaN/inf range, non-finite pose, beam count
// outside 2..65535, bad ROBOTLASER1 geometry). Views in the result point into `line`.
Expected<CarmenLine> ParseCarmenLine(std::string_view line, const CarmenParseContext& ctx);

}  // namespace tessera
