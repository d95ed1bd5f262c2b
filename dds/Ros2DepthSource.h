#pragma once
// `tessera depth --source ros2`: depth images from a ROS 2 camera driver
// (sensor_msgs/Image, 16UC1 or 32FC1) with their calibration (sensor_msgs/CameraInfo),
// each posed at its own header stamp (dds/Ros2Poser.h: the transform tree, odometry,
// or fixed poses) and taken through the depth path every depth source shares
// (components/DepthFramePipeline.h: planar scan, Kinect model). An image waits up to
// the pose wait for the transforms of its stamp; one without a pose, or without a
// camera calibration of its own size, is counted and never published.
//
// The frame a depth scan is posed in has x along the optical axis and z up
// (components/DepthScan.h). An image's header.frame_id is, by sensor_msgs/Image's
// convention, the camera's optical frame (z along the axis, x right, y down): it is
// looked up with SensorAxes::kOptical, turned to body axes. `camera_frame`, when
// given, names a body frame (camera_link, camera_depth_frame) instead, looked up as is.
#include <cstdint>
#include <stop_token>
#include <string>

#include "components/DepthFramePipeline.h"
#include "components/DepthScan.h"
#include "components/KinectModel.h"
#include "components/SensorModelSink.h"
#include "core/Expected.h"
#include "dds/DdsContext.h"
#include "dds/Ros2Poser.h"

namespace tessera {

class SourceStatusPublisher;

// Camera calibrations kept at once (one per frame id seen); beyond, a CameraInfo naming
// a new frame is refused: frame ids come off the network.
inline constexpr size_t kRos2DepthMaxCameraFrames = 64;

struct Ros2DepthSourceOptions {
  std::string sensor_id;  // names the source in its log lines
  std::string image_topic = kRos2DepthImageTopic;
  std::string camera_info_topic = kRos2DepthCameraInfoTopic;
  // The body frame the scan is posed in (x along the optical axis, z up); empty: each
  // image's header.frame_id, an optical frame. Images are matched to calibrations by
  // header.frame_id whatever this is.
  std::string camera_frame;
  Ros2PoseOptions pose;
  DepthScanOptions scan;
  KinectModelOptions model;
  int64_t max_frames = 0;  // published frames; 0: no limit
  Status validate() const;
};

struct Ros2DepthCounters {
  uint64_t received = 0;        // Image samples taken off the topic
  uint64_t published = 0;       // models the sink took
  uint64_t rejected = 0;        // malformed or invalid Image (encoding, size, step x height, stamp)
  uint64_t no_camera_info = 0;  // no CameraInfo of the image's frame and size: not published
  uint64_t camera_info_received = 0;
  uint64_t camera_info_rejected = 0;  // malformed or invalid CameraInfo, or one frame too many
  PoseCounters pose;                  // no_transform, tilted, late
  DepthCounters depth;  // bad_frames: posed frames the scanner, the model or the sink refused; beams, pixels
};

// Runs until a stop or max_frames, publishing each posed frame's sample (stamp_ns: the
// image's header stamp) to `sink`. `status`, when given, gets the counters at most once
// a second and at the end (tessera/source_status). Refusals are reported on stderr, at
// most one line a second per kind. Errors: invalid options, a reader that could not be
// created.
Expected<Ros2DepthCounters> RunRos2DepthSource(DdsContext& ctx, const Ros2DepthSourceOptions& options,
                                               SensorModelSink& sink, SourceStatusPublisher* status,
                                               std::stop_token stop);

}  // namespace tessera
