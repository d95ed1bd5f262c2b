#pragma once
// Where a sensor was when it took a reading, from the transform tree: the planar
// T_world_vehicle and T_vehicle_sensor a sensor model carries, at the reading's own
// stamp. The 3D chain world -> ... -> sensor frame is projected onto the world's
// plane (tf/PlanarProjection.h); a sensor frame that leans more than max_tilt_rad
// measures no horizontal plane, and its reading is refused, never flattened.
#include <cstdint>
#include <string>

#include "core/Expected.h"
#include "core/Pose2.h"
#include "tf/LookupFailure.h"
#include "tf/TransformBuffer.h"

namespace tessera {

// Where the sensor's mount on the vehicle comes from.
enum class MountSource {
  kTransforms,  // the tree's base_frame -> sensor frame (tf_static, usually)
  kFixed,       // SensorPoseLookupOptions::T_vehicle_sensor (a robot that publishes no mount)
};

// The axes of the sensor frame the readings name (REP 103).
enum class SensorAxes {
  kBody,     // x forward, y left, z up: a laser's frame, a camera's body frame
  kOptical,  // z forward, x right, y down: a camera's optical frame (sensor_msgs/Image's
             // header.frame_id by convention); turned to body axes before projecting
};

struct SensorPoseLookupOptions {
  std::string world_frame = "map";      // the map's frame; "odom" for a robot without localisation
  std::string base_frame = "base_link";  // the vehicle's frame
  double max_tilt_rad = 2.0 * M_PI / 180.0;
  MountSource mount = MountSource::kTransforms;
  Pose2 T_vehicle_sensor;  // kFixed only
  SensorAxes sensor_axes = SensorAxes::kBody;  // kTransforms only
  Status validate() const;
};

enum class PoseOutcome {
  kPosed,        // T_world_vehicle and T_vehicle_sensor are set
  kNoTransform,  // a link of the chain has no transform at the stamp (failure says why)
  kTilted,       // found, but the sensor leans beyond max_tilt_rad
};

struct SensorPoseResult {
  PoseOutcome outcome = PoseOutcome::kNoTransform;
  Pose2 T_world_vehicle;
  Pose2 T_vehicle_sensor;
  double tilt_rad = 0.0;                              // kPosed, kTilted
  LookupFailure failure = LookupFailure::kUnknownFrame;  // kNoTransform
  std::string message;                                // kNoTransform, kTilted: names frames and stamp
};

// Whether waiting can turn this result into a pose: transforms not yet received (a
// frame not yet known, a tree not yet joined, a stamp after the newest sample) may
// still arrive; a stamp too old, a gap or a tilt never change.
bool MayResolveLater(const SensorPoseResult& result);

// The sensor's pose at `stamp_ns`. T_world_sensor is the projection of the 3D chain
// world_frame -> sensor_frame; T_world_vehicle that of world_frame -> base_frame;
// T_vehicle_sensor = T_world_vehicle^-1 * T_world_sensor (kTransforms), so that their
// product is exactly the projected sensor pose, or the fixed mount (kFixed, where the
// sensor's tilt is the vehicle's). An empty sensor_frame is kNoTransform (kUnknownFrame).
SensorPoseResult LookupSensorPose(const TransformBuffer& transforms, const SensorPoseLookupOptions& options,
                                  const std::string& sensor_frame, int64_t stamp_ns);

}  // namespace tessera
