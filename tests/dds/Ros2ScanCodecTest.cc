#include "dds/Ros2ScanCodec.h"

#include <gtest/gtest.h>

#include <cmath>

namespace tessera {
namespace {

sensor_msgs::msg::dds_::LaserScan_ Scan(size_t n) {
  sensor_msgs::msg::dds_::LaserScan_ s;
  s.angle_min(-1.0f);
  s.angle_increment(0.01f);
  s.angle_max(static_cast<float>(-1.0 + 0.01 * (n - 1)));
  s.range_min(0.2f);
  s.range_max(20.0f);
  s.ranges().assign(n, 3.0f);
  return s;
}

TEST(Ros2ScanCodec, ConvertsGeometryAndReadings) {
  auto s = Scan(201);
  s.ranges()[0] = std::numeric_limits<float>::infinity();
  s.ranges()[1] = 25.0f;  // above range_max: no return
  s.header().stamp().sec(12);
  s.header().stamp().nanosec(500000000u);
  auto out = LaserScanFromRos2(s);
  ASSERT_TRUE(out.ok()) << out.error().ToString();
  EXPECT_EQ(out->geometry.beam_count, 201);
  EXPECT_NEAR(out->geometry.first_angle_rad, -1.0, 1e-7);
  EXPECT_NEAR(out->geometry.angle_increment_rad, 0.01, 1e-7);
  EXPECT_DOUBLE_EQ(out->stamp_s, 12.5);
  EXPECT_GE(out->ranges_m[0], out->max_range_m);
  EXPECT_GE(out->ranges_m[1], out->max_range_m);
  EXPECT_FLOAT_EQ(out->ranges_m[2], 3.0f);
}

TEST(Ros2ScanCodec, RejectsInconsistentAndInvalidScans) {
  auto s = Scan(201);
  s.ranges().resize(150);
  EXPECT_EQ(LaserScanFromRos2(s).error().kind, ErrorKind::kInconsistent);
  s = Scan(201);
  s.angle_increment(0.0f);
  EXPECT_EQ(LaserScanFromRos2(s).error().kind, ErrorKind::kInvalidArgument);
  s = Scan(201);
  s.range_max(std::numeric_limits<float>::quiet_NaN());
  EXPECT_FALSE(LaserScanFromRos2(s).ok());
  s = Scan(201);
  s.ranges().clear();
  EXPECT_FALSE(LaserScanFromRos2(s).ok());
}

}  // namespace
}  // namespace tessera
