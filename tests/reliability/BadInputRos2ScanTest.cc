// Bad-input matrix, row "rt/scan" (ROS 2 sensor_msgs/LaserScan, dds/Ros2ScanCodec,
// docs/reliability.md). The converter is stateless: its Status is the signal, and the
// laser (dds/Ros2ScanSource.cc) counts rejected scans and logs the message.
// Single bad readings are kept by REP 117 and counted by the model builder
// (ModelBuildStats: beams_invalid, beams_no_return), whose beam then carries no
// information: checked here on the model, the only way a scan reaches the map.
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "Ros2LaserScanPubSubTypes.h"
#include "components/DiracModel.h"
#include "dds/Ros2ScanCodec.h"
#include "tests/reliability/BadInputSupport.h"

namespace tessera {
namespace {

using reliability::ExpectTruncatedPayloadsRefused;
using reliability::FailsWith;
using Ros2Scan = sensor_msgs::msg::dds_::LaserScan_;

Ros2Scan GoodRos2Scan(size_t n = 181) {
  Ros2Scan s;
  s.header().stamp().sec(1'700'000'000);
  s.header().stamp().nanosec(5);
  s.header().frame_id("laser");
  s.angle_min(static_cast<float>(-M_PI / 2));
  s.angle_increment(static_cast<float>(M_PI / 180));
  s.angle_max(static_cast<float>(-M_PI / 2 + M_PI / 180 * (n - 1)));
  s.range_min(0.1f);
  s.range_max(30.0f);
  s.ranges().assign(n, 4.0f);
  return s;
}

// Converts and builds the model; true when the beam carries no information at all.
bool BeamIsEmpty(const PolarModel& m, int b) {
  for (int i = 0; i < m.radial().cell_count; ++i)
    if (m.at(b, i) != 0.0f) return false;
  return true;
}

// A scan with single bad readings: accepted, the readings counted, their beams empty,
// every other beam as in the good scan.
void ExpectReadingsDropped(const Ros2Scan& bad, const std::vector<int>& beams, int invalid, int no_return) {
  auto scan = LaserScanFromRos2(bad);
  ASSERT_TRUE(scan.ok()) << scan.error().ToString();
  ModelBuildStats stats;
  auto model = BuildDiracModel(*scan, DiracModelOptions{}, &stats);
  ASSERT_TRUE(model.ok()) << model.error().ToString();
  EXPECT_EQ(stats.beams_invalid, invalid);
  EXPECT_EQ(stats.beams_no_return, no_return);
  auto good = BuildDiracModel(*LaserScanFromRos2(GoodRos2Scan(bad.ranges().size())), DiracModelOptions{});
  ASSERT_TRUE(good.ok());
  for (int b = 0; b < model->beams().beam_count; ++b) {
    const bool bad_beam = std::find(beams.begin(), beams.end(), b) != beams.end();
    if (bad_beam) {
      EXPECT_TRUE(BeamIsEmpty(*model, b)) << "beam " << b;
    } else {
      for (int i = 0; i < model->radial().cell_count; ++i) ASSERT_EQ(model->at(b, i), good->at(b, i)) << b << "," << i;
    }
  }
}

TEST(BadInput, Ros2Scan_Truncated) {
  ExpectTruncatedPayloadsRefused<sensor_msgs::msg::dds_::LaserScan_PubSubType>(GoodRos2Scan(), {6u});
  Ros2Scan empty = GoodRos2Scan();
  empty.ranges().clear();
  EXPECT_TRUE(FailsWith(LaserScanFromRos2(empty), ErrorKind::kInconsistent, "0 ranges (need 1..65535)"));
  Ros2Scan cut = GoodRos2Scan();
  cut.ranges().resize(100);  // the angles still declare 181
  EXPECT_TRUE(FailsWith(LaserScanFromRos2(cut), ErrorKind::kInconsistent, "declare 181 beams but 100 ranges"));
}

TEST(BadInput, Ros2Scan_Oversized) {
  Ros2Scan many = GoodRos2Scan();
  many.ranges().assign(70000, 4.0f);
  many.angle_increment(1e-5f);
  many.angle_max(many.angle_min() + 1e-5f * 69999);
  EXPECT_TRUE(FailsWith(LaserScanFromRos2(many), ErrorKind::kInconsistent, "70000 ranges (need 1..65535)"));
  Ros2Scan far = GoodRos2Scan();
  far.range_max(1e7f);  // would size a model of 2e8 radial cells
  EXPECT_TRUE(FailsWith(LaserScanFromRos2(far), ErrorKind::kOutOfRange, "range_max"));
  // A reading above range_max is a no-return (REP 117): kept, counted, no information.
  Ros2Scan above = GoodRos2Scan();
  above.ranges()[10] = 1e30f;
  ExpectReadingsDropped(above, {10}, 0, 1);
}

TEST(BadInput, Ros2Scan_NaN) {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  Ros2Scan angle = GoodRos2Scan();
  angle.angle_min(nan);
  EXPECT_TRUE(FailsWith(LaserScanFromRos2(angle), ErrorKind::kInvalidArgument, "angles must be finite"));
  Ros2Scan inc = GoodRos2Scan();
  inc.angle_increment(inf);
  EXPECT_TRUE(FailsWith(LaserScanFromRos2(inc), ErrorKind::kInvalidArgument, "angles must be finite"));
  Ros2Scan rmax = GoodRos2Scan();
  rmax.range_max(nan);
  EXPECT_TRUE(FailsWith(LaserScanFromRos2(rmax), ErrorKind::kInvalidArgument, "range_min/range_max"));
  // NaN readings are "invalid" (REP 117), -inf too; +inf is "no return".
  Ros2Scan readings = GoodRos2Scan();
  readings.ranges()[3] = nan;
  readings.ranges()[4] = -inf;
  readings.ranges()[5] = inf;
  ExpectReadingsDropped(readings, {3, 4, 5}, 2, 1);
}

TEST(BadInput, Ros2Scan_Negative) {
  Ros2Scan rmin = GoodRos2Scan();
  rmin.range_min(-1.0f);
  EXPECT_TRUE(FailsWith(LaserScanFromRos2(rmin), ErrorKind::kInvalidArgument, "0 <= range_min < range_max"));
  Ros2Scan rmax = GoodRos2Scan();
  rmax.range_max(-30.0f);
  EXPECT_TRUE(FailsWith(LaserScanFromRos2(rmax), ErrorKind::kInvalidArgument, "0 <= range_min < range_max"));
  Ros2Scan sec = GoodRos2Scan();
  sec.header().stamp().sec(-1);
  EXPECT_TRUE(FailsWith(LaserScanFromRos2(sec), ErrorKind::kOutOfRange, "header stamp -1 s"));
  // Negative readings and readings below range_min are invalid readings, not a bad scan.
  Ros2Scan readings = GoodRos2Scan();
  readings.ranges()[0] = -4.0f;
  readings.ranges()[1] = 0.05f;  // below range_min 0.1
  ExpectReadingsDropped(readings, {0, 1}, 2, 0);
}

TEST(BadInput, Ros2Scan_InconsistentSizes) {
  Ros2Scan span = GoodRos2Scan();
  span.angle_max(static_cast<float>(M_PI));  // declares 271 beams, 181 present
  EXPECT_TRUE(FailsWith(LaserScanFromRos2(span), ErrorKind::kInconsistent, "beams but 181 ranges are present"));
  Ros2Scan intensities = GoodRos2Scan();
  intensities.intensities().assign(180, 1.0f);
  EXPECT_TRUE(FailsWith(LaserScanFromRos2(intensities), ErrorKind::kInconsistent, "180 intensities for 181 ranges"));
  Ros2Scan with = GoodRos2Scan();
  with.intensities().assign(181, 1.0f);  // one per range: fine
  EXPECT_TRUE(LaserScanFromRos2(with).ok());
  Ros2Scan order = GoodRos2Scan();
  order.range_min(40.0f);  // above range_max
  EXPECT_TRUE(FailsWith(LaserScanFromRos2(order), ErrorKind::kInvalidArgument, "range_min < range_max"));
}

TEST(BadInput, Ros2Scan_Timestamps) {
  // builtin_interfaces/Time: nanosec must be < 1e9.
  Ros2Scan ns = GoodRos2Scan();
  ns.header().stamp().nanosec(1'500'000'000u);
  EXPECT_TRUE(FailsWith(LaserScanFromRos2(ns), ErrorKind::kOutOfRange, "nanosec < 1e9"));
  // A valid stamp far in the future or past is converted as it is: it is not used
  // downstream (the model is stamped with the laser's clock, which fusion checks).
  Ros2Scan future = GoodRos2Scan();
  future.header().stamp().sec(2'000'000'000);
  auto f = LaserScanFromRos2(future);
  ASSERT_TRUE(f.ok());
  EXPECT_DOUBLE_EQ(f->stamp_s, 2e9 + 5e-9);
  Ros2Scan past = GoodRos2Scan();
  past.header().stamp().sec(0);
  EXPECT_TRUE(LaserScanFromRos2(past).ok());
}

}  // namespace
}  // namespace tessera
