#pragma once
// ROS 2 sensor_msgs/LaserScan (idl/Ros2LaserScan.idl) -> LaserScan, with validation.
// REP 117: NaN is an invalid reading, +inf "no return"; readings above range_max
// are no-returns and readings below range_min invalid.
#include "Ros2LaserScan.h"
#include "components/LaserScan.h"
#include "core/Expected.h"

namespace tessera {

Expected<LaserScan> LaserScanFromRos2(const sensor_msgs::msg::dds_::LaserScan_& in);

}  // namespace tessera
