#pragma once
// One depth frame's way to a sensor model, shared by every depth source (the TUM and
// NYU replays, ROS 2 cameras): the planar scan of the image (components/DepthScan.h),
// its Kinect model (components/KinectModel.h), and the sample that carries both poses
// and the frame's stamp. Pure: the caller publishes the sample.
#include <cstdint>

#include "components/DepthScan.h"
#include "components/KinectModel.h"
#include "core/Expected.h"
#include "core/PolarModel.h"
#include "core/Pose2.h"

namespace tessera {

// Counters of a depth source, over its life.
struct DepthCounters {
  uint64_t published = 0, bad_frames = 0, write_failures = 0;
  uint64_t beams_hit = 0, beams_no_return = 0, beams_no_data = 0;
  uint64_t pixels_no_data = 0, pixels_below_min = 0, pixels_beyond_max = 0, cells_protected = 0;
};

// Where and when one frame was taken.
struct DepthFramePose {
  int64_t stamp_ns = 0;    // the sample's stamp (the publisher may restamp it: dds/SensorModelPublisher.h)
  double stamp_s = 0.0;    // the scan's stamp, as the source records it
  Pose2 T_world_vehicle;
  Pose2 T_vehicle_sensor;  // the camera's mount (identity: the camera is the vehicle)
};

// Scans `image` with `scanner` (which must be of the image's size), builds the Kinect
// model and returns the sample (no sensor id or sequence: the sink sets them). The
// beam, pixel and protected-cell counts of the frame are added to `counters` when
// given. Errors: the image does not fit the scanner, or the model cannot be built.
Expected<SensorModelSample> DepthFrameToSample(const DepthScanner& scanner, const DepthImage& image,
                                               const KinectModelOptions& model, const DepthFramePose& pose,
                                               DepthCounters* counters = nullptr);

}  // namespace tessera
