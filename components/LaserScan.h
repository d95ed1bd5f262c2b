#pragma once
// One planar range scan as a sensor or a log gives it, before any model.
#include <cstdint>
#include <string>
#include <vector>

#include "core/PolarModel.h"
#include "core/Pose2.h"

namespace tessera {

struct LaserScan {
  double stamp_s = 0.0;           // as recorded; logs may give 0 or low precision
  // The stamp the model carries when the publisher stamps by reading (ROS 2: the header
  // stamp, exact, at which the pose was looked up); replays leave it 0 and are stamped
  // at publication (dds/SensorModelPublisher.h, ModelStamp).
  int64_t stamp_ns = 0;
  BeamGeometry geometry;          // beam angles in the sensor frame
  std::vector<float> ranges_m;    // one per beam; >= max_range_m means "no return"
  double min_range_m = 0.0;       // readings below are invalid
  double max_range_m = 81.91;     // the sensor's no-return code / maximum
  Pose2 T_world_vehicle;          // vehicle pose when the scan was taken
  Pose2 T_vehicle_sensor;         // sensor mount on the vehicle
};

}  // namespace tessera
