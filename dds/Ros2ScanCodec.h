#pragma once
// ROS 2 sensor_msgs/LaserScan (idl/Ros2LaserScan.idl) -> LaserScan, with validation.
// REP 117: NaN is an invalid reading, +inf "no return"; readings above range_max
// are no-returns and readings below range_min invalid.
#include "Ros2LaserScan.h"
#include "components/LaserScan.h"
#include "core/Expected.h"

namespace tessera {

// range_max must be below this (the models' own bound, components/DiracModel.cc):
// a larger one would size a model of millions of radial cells.
inline constexpr double kRos2ScanMaxRangeLimitM = 1e4;

// Rejects (whole, with the field in the message): non-finite angles or a zero
// increment; 0 or more than 65535 ranges, or a count that the angles contradict;
// intensities neither empty nor one per range (kInconsistent); range limits that
// are not 0 <= range_min < range_max < kRos2ScanMaxRangeLimitM; a header stamp with
// negative seconds or nanosec >= 1e9 (not a builtin_interfaces/Time). Single bad
// readings (NaN, negative) are kept: the models count them as invalid beams.
// The header stamp is converted but not judged against earlier scans here: the ROS 2
// source poses the scan at it and its model carries it, and fusion judges it against
// the sensor's earlier stamps (docs/reliability.md, "Timestamps").
Expected<LaserScan> LaserScanFromRos2(const sensor_msgs::msg::dds_::LaserScan_& in);

}  // namespace tessera
