#pragma once
// The frames a depth source gives `tessera depth`: a TUM RGB-D sequence (16-bit PNG
// frames with mocap poses) or one raw Kinect disparity PGM (NYU Depth V2), with
// their camera and how to load one frame.
#include <functional>
#include <string>
#include <vector>

#include "components/DepthImageIo.h"
#include "components/DepthScan.h"
#include "core/Expected.h"
#include "core/Pose2.h"

namespace tessera {

// One frame to load: a file, its time in the sequence and its pose (or why it has none).
struct DepthFrameRef {
  std::string path;
  double stamp_s = 0.0;
  Expected<Pose2> T_world_vehicle = Pose2{};
};

struct DepthSequence {
  std::vector<DepthFrameRef> frames;  // one pass, never empty
  double lap_gap_s = 0.0;             // after the last frame, before a pass repeats
  std::function<Expected<DepthImage>(const DepthFrameRef&)> load;
  ImageSize size;
  PinholeIntrinsics intrinsics;
  std::string description;  // for the start-up line

  // dir: the dataset folder (associations.txt, camera.yaml); calibration: another
  // camera.yaml, or empty. rate_hz: the lap gap of a one-frame sequence.
  static Expected<DepthSequence> OpenTum(const std::string& dir, const std::string& calibration, double rate_hz);
  // path: the .pgm or its folder (NYU_depth.pgm); calibration: another
  // kinect_disparity_calibration.yaml, or empty. One frame, a fixed camera at the
  // world origin, repeated every 1 / rate_hz s.
  static Expected<DepthSequence> OpenNyu(const std::string& path, const std::string& calibration, double rate_hz);
};

}  // namespace tessera
