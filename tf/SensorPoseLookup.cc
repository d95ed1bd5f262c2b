#include "tf/SensorPoseLookup.h"

#include <cmath>
#include <cstdio>

#include "tf/PlanarProjection.h"

namespace tessera {

namespace {

std::string DegreesText(double rad) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", rad * 180.0 / M_PI);
  return b;
}

std::string StampText(int64_t stamp_ns) {
  char b[48];
  std::snprintf(b, sizeof b, "%.9f s", static_cast<double>(stamp_ns) * 1e-9);
  return b;
}

// T_optical_body: body axes (x forward, y left, z up) in the optical frame (z forward,
// x right, y down): body x = optical z, body y = -optical x, body z = -optical y. The
// inverse of the rotation ROS 2 cameras publish from body to optical (roll -90 deg,
// yaw -90 deg; quaternion x -0.5, y 0.5, z -0.5, w 0.5).
Transform3 OpticalToBody() {
  return {Eigen::Quaterniond(0.5, -0.5, 0.5, -0.5).conjugate(), Eigen::Vector3d::Zero()};
}

SensorPoseResult NoTransform(LookupFailure failure, std::string message) {
  SensorPoseResult r;
  r.outcome = PoseOutcome::kNoTransform;
  r.failure = failure;
  r.message = std::move(message);
  return r;
}

}  // namespace

Status SensorPoseLookupOptions::validate() const {
  if (world_frame.empty()) return MakeError(ErrorKind::kInvalidArgument, "the world frame must be named");
  if (base_frame.empty()) return MakeError(ErrorKind::kInvalidArgument, "the base (vehicle) frame must be named");
  // Above 90 degrees a sensor looks more down (or up) than across: no planar reading.
  if (!std::isfinite(max_tilt_rad) || !(max_tilt_rad >= 0.0) || !(max_tilt_rad <= M_PI / 2))
    return MakeError(ErrorKind::kInvalidArgument, "the tilt limit must be in [0, 90] degrees");
  if (mount == MountSource::kFixed && !T_vehicle_sensor.isFinite())
    return MakeError(ErrorKind::kInvalidArgument, "the fixed mount must be finite");
  return OkStatus();
}

bool MayResolveLater(const SensorPoseResult& r) {
  if (r.outcome != PoseOutcome::kNoTransform) return false;
  switch (r.failure) {
    case LookupFailure::kUnknownFrame:
    case LookupFailure::kNoPath:
    case LookupFailure::kStampInFuture:
      return true;
    case LookupFailure::kStampTooOld:
    case LookupFailure::kGap:
      return false;
  }
  return false;
}

SensorPoseResult LookupSensorPose(const TransformBuffer& tf, const SensorPoseLookupOptions& o,
                                  const std::string& sensor_frame, int64_t stamp_ns) {
  if (o.mount == MountSource::kTransforms && sensor_frame.empty())
    return NoTransform(LookupFailure::kUnknownFrame, "the reading names no frame (header.frame_id is empty)");
  LookupFailure failure = LookupFailure::kUnknownFrame;
  auto T_world_base = tf.lookup(o.world_frame, o.base_frame, stamp_ns, &failure);
  if (!T_world_base) return NoTransform(failure, T_world_base.error().message + " at " + StampText(stamp_ns));
  const PlanarProjection vehicle = ProjectToPlane(*T_world_base);

  SensorPoseResult r;
  r.T_world_vehicle = vehicle.pose;
  if (o.mount == MountSource::kFixed) {
    r.T_vehicle_sensor = o.T_vehicle_sensor;
    r.tilt_rad = vehicle.tilt_rad;
  } else {
    auto T_world_sensor = tf.lookup(o.world_frame, sensor_frame, stamp_ns, &failure);
    if (!T_world_sensor) return NoTransform(failure, T_world_sensor.error().message + " at " + StampText(stamp_ns));
    if (o.sensor_axes == SensorAxes::kOptical) *T_world_sensor = *T_world_sensor * OpticalToBody();
    const PlanarProjection sensor = ProjectToPlane(*T_world_sensor);
    r.T_vehicle_sensor = vehicle.pose.inverse() * sensor.pose;
    r.tilt_rad = sensor.tilt_rad;
  }
  if (r.tilt_rad > o.max_tilt_rad) {
    r.outcome = PoseOutcome::kTilted;
    r.message = "frame " + (o.mount == MountSource::kFixed ? o.base_frame : sensor_frame) + " leans " +
                DegreesText(r.tilt_rad) + " degrees from " + o.world_frame + "'s vertical (limit " +
                DegreesText(o.max_tilt_rad) + ") at " + StampText(stamp_ns);
    return r;
  }
  r.outcome = PoseOutcome::kPosed;
  return r;
}

}  // namespace tessera
