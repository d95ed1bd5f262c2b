#pragma once
// An analytic room for the depth-frame tests: the inside of an axis-aligned box (four
// walls, floor, ceiling), rendered as the depth image a pinhole camera inside it sees.
// Depth is the camera-frame z of the first surface, as a Kinect or TUM frame stores it.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "components/DepthScan.h"
#include "tf/Transform3.h"
#include "wavelet/DepthFrameOctreeInserter.h"

namespace tessera::testing {

struct RoomBox {
  Eigen::Vector3d min_m{-1.95, -1.45, 0.05};
  Eigen::Vector3d max_m{1.95, 1.45, 2.35};
};

// The camera (optical frame: x right, y down, z forward) at position_m, its optical
// axis horizontal along yaw_rad and pitched down by pitch_rad.
inline Transform3 CameraLookingAlong(const Eigen::Vector3d& position_m, double yaw_rad, double pitch_rad = 0.0) {
  const Eigen::Vector3d forward(std::cos(yaw_rad) * std::cos(pitch_rad), std::sin(yaw_rad) * std::cos(pitch_rad),
                                -std::sin(pitch_rad));
  const Eigen::Vector3d right(std::sin(yaw_rad), -std::cos(yaw_rad), 0.0);
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d R;
  R.col(0) = right;
  R.col(1) = down;
  R.col(2) = forward;
  return {Eigen::Quaterniond(R).normalized(), position_m};
}

// Parameter t of the exit of o + t d from the box (o inside), d not normalised.
inline double ExitParameter(const RoomBox& room, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  double t = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (d[a] > 1e-12) t = std::min(t, (room.max_m[a] - o[a]) / d[a]);
    if (d[a] < -1e-12) t = std::min(t, (room.min_m[a] - o[a]) / d[a]);
  }
  return t;
}

// The depth image of the room from T_world_camera: with the ray (u - cx)/fx, (v - cy)/fy, 1
// in the camera frame, the exit parameter is the depth itself.
inline DepthImage RenderRoom(const RoomBox& room, const DepthCamera& camera, const Transform3& T_world_camera) {
  DepthImage img;
  img.width = camera.width_px;
  img.height = camera.height_px;
  img.depth_m.resize(static_cast<size_t>(img.width) * static_cast<size_t>(img.height));
  const PinholeIntrinsics& k = camera.intrinsics;
  for (int v = 0; v < img.height; ++v)
    for (int u = 0; u < img.width; ++u) {
      const Eigen::Vector3d ray((u - k.cx_px) / k.fx_px, (v - k.cy_px) / k.fy_px, 1.0);
      img.depth_m[static_cast<size_t>(v) * static_cast<size_t>(img.width) + static_cast<size_t>(u)] =
          static_cast<float>(ExitParameter(room, T_world_camera.translation_m, T_world_camera.rotation * ray));
    }
  return img;
}

}  // namespace tessera::testing
