#include "components/CarmenLine.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "components/CarmenFieldParser.h"

namespace tessera {
namespace {

using carmen::CarmenFieldParser;
using carmen::IsRecordType;
using carmen::IsSpace;
using carmen::Quote;
using carmen::Tokenize;
constexpr auto FieldCountMessage = &CarmenFieldParser::FieldCountMessage;

// --- Record parsers: `t` includes the record type at t[0] --------------------------

Expected<CarmenLine> ParseParam(const CarmenFieldParser& p, const std::vector<std::string_view>& t) {
  // Three shapes occur: "PARAM name value", the old "PARAM name value host ts" and
  // "PARAM name value ipc_ts host logger_ts".
  const size_t fields = t.size() - 1;
  if (fields != 2 && fields != 4 && fields != 5)
    return p.error(ErrorKind::kInconsistent,
                   FieldCountMessage(fields, "2, 4 or 5 fields (name value [[ipc_timestamp] hostname timestamp])"));
  double ignored = 0.0;
  if (fields == 4) {
    if (auto e = p.finite(t[4], "timestamp", &ignored)) return *e;
  } else if (fields == 5) {
    if (auto e = p.finite(t[3], "ipc_timestamp", &ignored)) return *e;
    if (auto e = p.finite(t[5], "logger_timestamp", &ignored)) return *e;
  }
  // The reader uses this one; catching a bad value here keeps the reader free of parsing.
  if (t[1] == "robot_frontlaser_offset") {
    if (auto e = p.finite(t[2], "robot_frontlaser_offset value", &ignored)) return *e;
  }
  return CarmenLine{CarmenParam{std::string(t[1]), std::string(t[2])}};
}

Expected<CarmenLine> ParseOdom(const CarmenFieldParser& p, const std::vector<std::string_view>& t) {
  if (t.size() != 10)
    return p.error(
        ErrorKind::kInconsistent,
        FieldCountMessage(t.size() - 1, "9 fields (x y theta tv rv accel ipc_timestamp hostname logger_timestamp)"));
  CarmenOdom odom;
  if (auto e = p.pose(t, 1, "pose", &odom.pose)) return *e;
  if (auto e = p.finite(t[4], "tv", &odom.tv_mps)) return *e;
  if (auto e = p.finite(t[5], "rv", &odom.rv_radps)) return *e;
  if (auto e = p.finite(t[6], "accel", &odom.accel_mps2)) return *e;
  if (auto e = p.trailer(t, 7, &odom.ipc_stamp)) return *e;
  return CarmenLine{std::move(odom)};
}

Expected<CarmenLine> ParseFlaser(const CarmenFieldParser& p, const std::vector<std::string_view>& t) {
  if (t.size() < 2) return p.error(ErrorKind::kInconsistent, "has no range count");
  constexpr size_t kAfterRanges = 9;  // x y theta odom_x odom_y odom_theta ipc host logger
  int64_t n = 0;
  if (auto e = p.declaredCount(t, 1, "ranges", 2, kAfterRanges, &n)) return *e;
  if (auto e = p.noExtraFields(t.size(), 2 + static_cast<size_t>(n) + kAfterRanges)) return *e;
  CarmenFlaser f;
  if (auto e = p.ranges(t, 2, n, &f.ranges_m)) return *e;
  const size_t at = 2 + static_cast<size_t>(n);
  if (auto e = p.pose(t, at, "pose", &f.robot_pose)) return *e;
  if (auto e = p.pose(t, at + 3, "odom pose", &f.odom_pose)) return *e;
  if (auto e = p.trailer(t, at + 6, &f.ipc_stamp)) return *e;
  return CarmenLine{std::move(f)};
}

Expected<CarmenLine> ParseRobotLaser(const CarmenFieldParser& p, const std::vector<std::string_view>& t) {
  constexpr size_t kHeader = 8;  // laser_type .. num_readings, after the record type
  if (t.size() < 1 + kHeader)
    return p.error(ErrorKind::kInconsistent, FieldCountMessage(t.size() - 1, "at least 8 header fields"));
  CarmenRobotLaser r;
  int64_t integer = 0;
  if (auto e = p.integer(t[1], "laser_type", &integer)) return *e;
  r.laser_type =
      static_cast<int>(std::clamp<int64_t>(integer, std::numeric_limits<int>::min(), std::numeric_limits<int>::max()));
  double start = 0.0, resolution = 0.0;
  if (auto e = p.finite(t[2], "start_angle", &start)) return *e;
  if (auto e = p.finite(t[3], "field_of_view", &r.field_of_view_rad)) return *e;
  if (auto e = p.finite(t[4], "angular_resolution", &resolution)) return *e;
  if (auto e = p.finite(t[5], "maximum_range", &r.maximum_range_m)) return *e;
  if (auto e = p.finite(t[6], "accuracy", &r.accuracy_m)) return *e;
  if (auto e = p.integer(t[7], "remission_mode", &integer)) return *e;
  r.remission_mode =
      static_cast<int>(std::clamp<int64_t>(integer, std::numeric_limits<int>::min(), std::numeric_limits<int>::max()));

  int64_t n = 0;
  if (auto e = p.declaredCount(t, 8, "ranges", 1, 1, &n)) return *e;  // then num_remissions
  const size_t rem_at = 9 + static_cast<size_t>(n);
  constexpr size_t kAfterRemissions = 14;  // laser pose, robot pose, tv rv fwd side turn, ipc host logger
  int64_t k = 0;
  if (auto e = p.integer(t[rem_at], "remission count", &k)) return *e;
  if (k < 0 || k > kCarmenMaxBeamCount)
    return p.error(ErrorKind::kOutOfRange,
                   "declares " + std::to_string(k) + " remissions; accepted 0.." + std::to_string(kCarmenMaxBeamCount));
  // Both counts are known now, so one message can say what the line should have held.
  const size_t expected = rem_at + 1 + static_cast<size_t>(k) + kAfterRemissions;
  if (t.size() != expected)
    return p.error(ErrorKind::kInconsistent,
                   "declares " + std::to_string(n) + " ranges and " + std::to_string(k) + " remissions, which needs " +
                       std::to_string(expected) + " fields, got " + std::to_string(t.size()) +
                       (t.size() > expected ? " (" + std::to_string(t.size() - expected) + " extra)" : ""));

  if (auto e = p.ranges(t, 9, n, &r.ranges_m)) return *e;
  r.remissions.resize(static_cast<size_t>(k));
  for (size_t i = 0; i < r.remissions.size(); ++i)
    if (auto e = p.finite(t[rem_at + 1 + i], "remission " + std::to_string(i), &r.remissions[i])) return *e;
  size_t at = rem_at + 1 + static_cast<size_t>(k);
  if (auto e = p.pose(t, at, "laser pose", &r.laser_pose)) return *e;
  if (auto e = p.pose(t, at + 3, "robot pose", &r.robot_pose)) return *e;
  at += 6;
  if (auto e = p.finite(t[at], "laser_tv", &r.laser_tv_mps)) return *e;
  if (auto e = p.finite(t[at + 1], "laser_rv", &r.laser_rv_radps)) return *e;
  if (auto e = p.finite(t[at + 2], "forward_safety_dist", &r.forward_safety_dist_m)) return *e;
  if (auto e = p.finite(t[at + 3], "side_safety_dist", &r.side_safety_dist_m)) return *e;
  if (auto e = p.finite(t[at + 4], "turn_axis", &r.turn_axis_m)) return *e;
  if (auto e = p.trailer(t, at + 5, &r.ipc_stamp)) return *e;

  r.geometry.first_angle_rad = start;
  r.geometry.angle_increment_rad = resolution;
  r.geometry.beam_count = static_cast<int>(n);
  r.geometry.beam_aperture_rad = std::abs(resolution);
  if (Status s = r.geometry.validate(); !s.ok())
    return p.error(ErrorKind::kOutOfRange, "geometry: " + s.error().message);
  return CarmenLine{std::move(r)};
}

Expected<CarmenLine> ParseNeff(const CarmenFieldParser& p, const std::vector<std::string_view>& t) {
  // "NEFF value" in most logs, "NEFF value ipc_ts host logger_ts" in mit-csail.
  if (t.size() != 2 && t.size() != 5)
    return p.error(ErrorKind::kInconsistent,
                   FieldCountMessage(t.size() - 1, "1 or 4 fields (value [ipc_timestamp hostname logger_timestamp])"));
  CarmenNeff neff;
  if (auto e = p.finite(t[1], "value", &neff.value)) return *e;
  if (t.size() == 5) {
    CarmenStamp ignored;
    if (auto e = p.trailer(t, 2, &ignored)) return *e;
  }
  return CarmenLine{neff};
}

}  // namespace

Expected<CarmenLine> ParseCarmenLine(std::string_view line, const CarmenParseContext& ctx) {
  size_t first = 0;
  while (first < line.size() && IsSpace(line[first])) ++first;
  if (first == line.size()) return CarmenLine{CarmenBlank{}};
  if (line[first] == '#') return CarmenLine{CarmenComment{line.substr(first + 1)}};

  const std::vector<std::string_view> t = Tokenize(line);
  const std::string_view type = t[0];
  if (!IsRecordType(type))
    return MakeError(ErrorKind::kParse, "line " + std::to_string(ctx.line_number) +
                                            ": not a CARMEN record (starts with " + Quote(type) + ")");
  const CarmenFieldParser p(ctx.line_number, type);
  if (type == "FLASER") return ParseFlaser(p, t);
  if (type == "ROBOTLASER1") return ParseRobotLaser(p, t);
  if (type == "ODOM") return ParseOdom(p, t);
  if (type == "PARAM") return ParseParam(p, t);
  if (type == "NEFF") return ParseNeff(p, t);
  return CarmenLine{CarmenUnknown{type}};
}

}  // namespace tessera
