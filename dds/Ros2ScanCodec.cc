#include "dds/Ros2ScanCodec.h"

#include <cmath>

namespace tessera {

Expected<LaserScan> LaserScanFromRos2(const sensor_msgs::msg::dds_::LaserScan_& in) {
  auto bad = [](ErrorKind k, const std::string& m) { return MakeError(k, "LaserScan: " + m); };
  const double a0 = in.angle_min(), a1 = in.angle_max(), inc = in.angle_increment();
  if (!std::isfinite(a0) || !std::isfinite(a1) || !std::isfinite(inc) || inc == 0.0)
    return bad(ErrorKind::kInvalidArgument, "angles must be finite and angle_increment non-zero");
  const size_t n = in.ranges().size();
  if (n == 0 || n > 65535) return bad(ErrorKind::kInconsistent, std::to_string(n) + " ranges (need 1..65535)");
  // REP: n = (angle_max - angle_min) / angle_increment + 1; drivers differ by one.
  const double declared = (a1 - a0) / inc + 1.0;
  if (std::abs(declared - static_cast<double>(n)) > 1.5)
    return bad(ErrorKind::kInconsistent, "angle_min/max/increment declare " + std::to_string(std::lround(declared)) +
                                             " beams but " + std::to_string(n) + " ranges are present");
  if (!in.intensities().empty() && in.intensities().size() != n)
    return bad(ErrorKind::kInconsistent, std::to_string(in.intensities().size()) + " intensities for " +
                                             std::to_string(n) + " ranges (need none or one per range)");
  const double rmin = in.range_min(), rmax = in.range_max();
  if (!std::isfinite(rmax) || !(rmax > 0.0) || !std::isfinite(rmin) || rmin < 0.0 || rmin >= rmax)
    return bad(ErrorKind::kInvalidArgument, "range_min/range_max must be finite with 0 <= range_min < range_max");
  if (!(rmax < kRos2ScanMaxRangeLimitM))
    return bad(ErrorKind::kOutOfRange, "range_max " + std::to_string(rmax) + " m is not below " +
                                           std::to_string(kRos2ScanMaxRangeLimitM) + " m");
  const auto& stamp = in.header().stamp();
  if (stamp.sec() < 0 || stamp.nanosec() >= 1000000000u)
    return bad(ErrorKind::kOutOfRange, "header stamp " + std::to_string(stamp.sec()) + " s + " +
                                           std::to_string(stamp.nanosec()) +
                                           " ns is not a time (sec >= 0, nanosec < 1e9)");
  LaserScan s;
  s.stamp_s = in.header().stamp().sec() + 1e-9 * in.header().stamp().nanosec();
  s.geometry = {a0, inc, static_cast<int>(n), std::abs(inc)};
  if (auto st = s.geometry.validate(); !st) return bad(st.error().kind, st.error().message);
  s.min_range_m = rmin;
  s.max_range_m = rmax;
  s.ranges_m.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const float r = in.ranges()[i];
    // The models read ">= max_range_m" as no return; NaN stays NaN (invalid).
    s.ranges_m[i] = (r > rmax) ? static_cast<float>(rmax) : r;
  }
  return s;
}

}  // namespace tessera
