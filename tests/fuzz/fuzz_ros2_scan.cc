// libFuzzer target for what `tessera laser --source ros2` does with bytes from the
// network: CDR deserialisation of sensor_msgs/LaserScan (idl/Ros2LaserScan.idl, Fast
// CDR as the DDS reader does), LaserScanFromRos2's validation (dds/Ros2ScanCodec.h),
// then the Dirac model the laser builds from an accepted scan.
// Beyond "no crash, no sanitizer report" it checks the converter's promises: a
// refusal has a message; an accepted scan has one range per ROS range, a geometry
// that validates and agrees with angle_min/angle_increment, 0 <= min < max <
// kRos2ScanMaxRangeLimitM, a finite stamp >= 0, and every reading kept as it came
// except those beyond range_max (held at range_max: no return); the model built from
// it has the scan's beams.
//
// Seeds in tests/fuzz/corpus/ros2_scan (written by make_ros2_scan_corpus.cc).
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "Ros2LaserScanPubSubTypes.h"
#include "components/DiracModel.h"
#include "dds/Ros2ScanCodec.h"
#include "dds/SensorModelCodec.h"
#include "tests/fuzz/FuzzCdr.h"

namespace {

void Require(bool condition) {
  if (!condition) std::abort();
}

bool SameFloat(float a, float b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  sensor_msgs::msg::dds_::LaserScan_ in;
  if (!tessera::fuzz::FromCdr<sensor_msgs::msg::dds_::LaserScan_PubSubType>(data, size, in)) return 0;
  const auto scan = tessera::LaserScanFromRos2(in);
  if (!scan) {
    Require(!scan.error().message.empty());
    return 0;
  }
  const size_t n = in.ranges().size();
  Require(scan->ranges_m.size() == n && static_cast<size_t>(scan->geometry.beam_count) == n);
  Require(scan->geometry.validate().ok());
  Require(scan->geometry.first_angle_rad == in.angle_min() && scan->geometry.angle_increment_rad == in.angle_increment());
  Require(scan->min_range_m >= 0.0 && scan->min_range_m < scan->max_range_m &&
          scan->max_range_m < tessera::kRos2ScanMaxRangeLimitM);
  Require(std::isfinite(scan->stamp_s) && scan->stamp_s >= 0.0);
  for (size_t i = 0; i < n; ++i) {
    const float r = in.ranges()[i];
    const float kept = scan->ranges_m[i];
    Require(!(kept > scan->max_range_m));
    Require(r > scan->max_range_m ? kept == static_cast<float>(scan->max_range_m) : SameFloat(kept, r));
  }
  // The model the laser publishes, built only within fusion's bound
  // (kMaxSensorModelCells): the builder has no bound of its own, and a scan the
  // converter accepts (65535 beams to 3 km) would make it allocate 17 GB.
  const tessera::DiracModelOptions model_options;
  const double cells = std::ceil(scan->max_range_m / model_options.range_cell_m);
  if (cells * static_cast<double>(n) > static_cast<double>(tessera::kMaxSensorModelCells)) return 0;
  tessera::ModelBuildStats stats;
  const auto model = tessera::BuildDiracModel(*scan, model_options, &stats);
  if (!model) {
    Require(!model.error().message.empty());
    return 0;
  }
  Require(static_cast<size_t>(model->beams().beam_count) == n);
  Require(static_cast<size_t>(stats.beams_hit + stats.beams_no_return + stats.beams_invalid) == n);
  return 0;
}
