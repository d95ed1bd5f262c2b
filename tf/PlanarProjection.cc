#include "tf/PlanarProjection.h"

#include <cmath>

namespace tessera {

PlanarProjection ProjectToPlane(const Transform3& T_world_frame) {
  const Eigen::Matrix3d R = T_world_frame.rotation.toRotationMatrix();
  PlanarProjection p;
  p.pose.x_m = T_world_frame.translation_m.x();
  p.pose.y_m = T_world_frame.translation_m.y();
  p.pose.yaw_rad = Pose2::NormalizeAngle(std::atan2(R(1, 0), R(0, 0)));
  // The frame's z axis in the world is R's third column; atan2 of its horizontal and
  // vertical parts keeps full precision near level, where acos(R(2, 2)) loses it.
  p.tilt_rad = std::atan2(std::hypot(R(0, 2), R(1, 2)), R(2, 2));
  return p;
}

}  // namespace tessera
