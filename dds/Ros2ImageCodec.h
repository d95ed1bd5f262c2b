#pragma once
// ROS 2 sensor_msgs/Image and sensor_msgs/CameraInfo (idl/Ros2Image.idl) -> the depth
// path's DepthImage and PinholeIntrinsics (components/DepthScan.h), with validation.
// Depth drivers publish 16UC1 in millimetres (0: no data) or 32FC1 in metres (NaN,
// infinities and 0: no data; REP 118); both become metres, with "no data" kept as the
// depth path reads it (components/DepthScan.h: NaN, infinite, 0 or negative).
#include <cstdint>
#include <string>

#include "Ros2Image.h"
#include "components/DepthScan.h"
#include "core/Expected.h"

namespace tessera {

// Image and camera sides above this are refused: a depth camera's image is at most a
// few thousand pixels wide, and a larger one would size the scanner's tables (and the
// converted image) from a number the network sent.
inline constexpr uint32_t kRos2ImageMaxSidePx = 8192;

// Frame ids longer than this are refused: the source keeps one camera calibration per
// frame id it sees.
inline constexpr size_t kRos2ImageMaxFrameIdBytes = 256;

// One depth image off the wire, converted.
struct Ros2DepthImage {
  DepthImage image;      // metres, row-major, "no data" as DepthImage reads it
  std::string frame_id;  // header.frame_id, one leading '/' dropped (as tf2 does)
  int64_t stamp_ns = 0;  // header.stamp
};

// One camera calibration off the wire, converted.
struct Ros2CameraInfo {
  int width = 0;
  int height = 0;
  PinholeIntrinsics intrinsics;  // from k: fx = k[0], cx = k[2], fy = k[4], cy = k[5]
  std::string frame_id;          // as Ros2DepthImage::frame_id
  int64_t stamp_ns = 0;
};

// Refuses (whole, with the field in the message): an encoding other than 16UC1 and
// 32FC1 (naming it); width or height 0 or above kRos2ImageMaxSidePx;
// is_bigendian other than 0 or 1; step below width x bytes per pixel; data whose size
// is not step x height (kInconsistent); a header stamp with negative seconds or
// nanosec >= 1e9; a frame id longer than kRos2ImageMaxFrameIdBytes. Rows are read
// `step` bytes apart (padding after each row's pixels is skipped), in the byte order
// is_bigendian gives.
Expected<Ros2DepthImage> DepthImageFromRos2(const sensor_msgs::msg::dds_::Image_& in);

// Refuses: width or height 0 or above kRos2ImageMaxSidePx; focal lengths k[0], k[4]
// not finite and > 0; a principal point (k[2], k[5]) not finite or outside the image
// ([0, width] x [0, height]); a header stamp or frame id as above. Distortion (d) is
// not applied: depth drivers publish rectified depth, or distortion small at the
// principal row the scan reads.
Expected<Ros2CameraInfo> CameraInfoFromRos2(const sensor_msgs::msg::dds_::CameraInfo_& in);

// Whether `info` calibrates `image`: same size. A calibration of another size (another
// resolution mode of the camera) must not be applied to it.
bool CameraInfoMatches(const Ros2CameraInfo& info, const DepthImage& image);

}  // namespace tessera
