#pragma once
// A 3D transform as the plane sees it: the planar pose (x, y, yaw) a 2D map takes, and
// how far the frame's z axis leans from vertical, so that a caller can refuse a
// sensor that measures no horizontal plane.
#include "core/Pose2.h"
#include "tf/Transform3.h"

namespace tessera {

struct PlanarProjection {
  // x, y of the translation; yaw of the frame's x axis projected onto the plane
  // (the z of a z-y-x Euler decomposition), in [-pi, pi).
  Pose2 pose;
  // The angle between the frame's z axis and the parent's z axis, in [0, pi]: 0 for a
  // level frame, pi for one mounted upside down.
  double tilt_rad = 0.0;
};

// T_world_frame projected onto the world's x-y plane.
PlanarProjection ProjectToPlane(const Transform3& T_world_frame);

}  // namespace tessera
