// Writes the seed files of tests/fuzz/corpus/ros2_scan/ (CDR-serialized
// sensor_msgs/LaserScan samples as a ROS 2 driver publishes them: a SICK-like 181-beam
// scan, one with intensities, NaN and +inf readings, a full turn). Not part of the
// build; link against a build tree's libraries, e.g.:
//   g++ -std=c++20 -I. -Ibuild/idl/gen tests/fuzz/make_ros2_scan_corpus.cc \
//     build/idl/libtessera_idl.a -lfastrtps -lfastcdr -o /tmp/make_ros2_scan_corpus
//   /tmp/make_ros2_scan_corpus tests/fuzz/corpus/ros2_scan
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <string>

#include "Ros2LaserScanPubSubTypes.h"
#include "tests/fuzz/CorpusCdr.h"

namespace {

using Scan = sensor_msgs::msg::dds_::LaserScan_;

bool Write(const std::string& path, Scan& s) {
  return tessera::fuzz::WriteCdr<sensor_msgs::msg::dds_::LaserScan_PubSubType>(path, s);
}

Scan Fan(int n, float first_rad, float increment_rad, float range_max_m) {
  Scan s;
  s.header().stamp().sec(1'700'000'000);
  s.header().stamp().nanosec(250'000'000);
  s.header().frame_id("laser");
  s.angle_min(first_rad);
  s.angle_increment(increment_rad);
  s.angle_max(first_rad + increment_rad * static_cast<float>(n - 1));
  s.scan_time(0.1f);
  s.time_increment(0.1f / static_cast<float>(n));
  s.range_min(0.1f);
  s.range_max(range_max_m);
  for (int i = 0; i < n; ++i) s.ranges().push_back(1.0f + 0.05f * static_cast<float>(i % 40));
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  const float deg = static_cast<float>(M_PI / 180.0);
  Scan sick = Fan(181, -90 * deg, deg, 30.0f);
  bool ok = Write(dir + "/sick_181", sick);
  Scan with_intensities = Fan(37, -45 * deg, 2.5f * deg, 8.0f);
  for (int i = 0; i < 37; ++i) with_intensities.intensities().push_back(static_cast<float>(i * 10));
  ok &= Write(dir + "/intensities_37", with_intensities);
  Scan special = Fan(19, 10 * deg, -5 * deg, 5.6f);  // decreasing angles, as some drivers send
  special.ranges()[2] = std::numeric_limits<float>::quiet_NaN();
  special.ranges()[5] = std::numeric_limits<float>::infinity();
  special.ranges()[7] = 0.05f;   // below range_min: invalid
  special.ranges()[9] = 9.0f;    // beyond range_max: no return
  special.ranges()[11] = -1.0f;  // negative: invalid
  ok &= Write(dir + "/special_readings_19", special);
  Scan turn = Fan(360, static_cast<float>(-M_PI), deg, 12.0f);
  turn.header().frame_id("base_scan");
  ok &= Write(dir + "/full_turn_360", turn);
  Scan one = Fan(1, 0.0f, deg, 4.0f);
  one.header().stamp().sec(0);
  one.header().stamp().nanosec(0);
  ok &= Write(dir + "/one_beam", one);
  return ok ? 0 : 1;
}
