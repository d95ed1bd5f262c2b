#pragma once
// Depth frames from files (shared/data/README.md §2-3): TUM RGB-D 16-bit PNG depth
// (via OpenCV imgcodecs), raw Kinect v1 disparity PGM (parsed here: the NYU/fakenect
// dumps store little-endian samples under a big-endian P5 header, which OpenCV
// would misread), TUM associations.txt and the small camera/calibration YAML files
// written for this project. The byte and text parsers are pure (fuzzable); only
// the Read* functions touch files. Errors name the file.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "components/DepthScan.h"
#include "core/Expected.h"

namespace tessera {

struct ImageSize {
  int width = 0;
  int height = 0;
};
inline constexpr ImageSize kKinectImageSize{640, 480};

// TUM: depth_m = value / depth_scale, 0 = no data. The PNG must be 16-bit single
// channel (kInconsistent otherwise) of exactly `expected` size (kInconsistent);
// a file that cannot be opened is kIo, one that does not decode kParse.
Expected<DepthImage> ReadTumDepthPng(const std::string& path, double depth_scale = 5000.0,
                                     ImageSize expected = kKinectImageSize);
// The same from bytes in memory (`source` names them in errors). The PNG header is
// checked (16-bit greyscale of exactly `expected` size) before anything is decoded.
Expected<DepthImage> DecodeTumDepthPng(std::span<const uint8_t> bytes, std::string_view source,
                                       double depth_scale = 5000.0, ImageSize expected = kKinectImageSize);

// Raw Kinect disparity d (11 bits) to metres: depth = p1 / (p2 − d) for d < p2,
// no data for d = no_reading_value, d >= p2 or a depth beyond max_depth_m.
// Defaults: NYU Depth V2 toolbox camera_params.m.
struct KinectDisparityCalibration {
  double depth_param1 = 351.3;
  double depth_param2 = 1092.5;
  int no_reading_value = 2047;
  double max_depth_m = 10.0;  // the NYU toolbox clamps to [0, 10] m
  Status validate() const;
};

// A raw 16-bit P5 frame: samples[v * width + u] in host order.
struct KinectRawFrame {
  int width = 0;
  int height = 0;
  int maxval = 0;
  std::vector<uint16_t> samples;
};

// Largest file any Read* function reads (a 640x480 depth PNG is about 0.4 MB, an
// associations.txt of a whole TUM sequence about 0.3 MB): bounds memory for a
// wrong or hostile path. Larger files are kOutOfRange before anything is read.
inline constexpr int64_t kMaxDepthInputFileBytes = int64_t{64} << 20;

// Largest accepted side of a raw frame (the Kinect's is 640): bounds allocation.
inline constexpr int kMaxRawPgmSidePx = 4096;

// Parses a whole "P5 W H MAXVAL" file: header tokens separated by whitespace, '#'
// comments allowed between them (Netpbm), exactly one whitespace byte after
// MAXVAL, then exactly W·H 16-bit samples, LITTLE-endian (fakenect/NYU
// convention). kParse for a malformed header, kOutOfRange for sizes outside
// 1..kMaxRawPgmSidePx or MAXVAL outside 256..65535 (8-bit PGMs are not disparity),
// kInconsistent for truncated or trailing data.
Expected<KinectRawFrame> ParseKinectRawPgm(std::span<const uint8_t> bytes);

struct DisparityStats {
  int64_t no_reading = 0;    // d == no_reading_value
  int64_t out_of_domain = 0; // other d with no depth (d >= p2, depth > max)
  int min_raw = 0;           // over the valid samples; 0 when none
  int max_raw = 0;
};

// Precondition: calibration valid (checked).
DepthImage DisparityToDepth(const KinectRawFrame& frame, const KinectDisparityCalibration& calibration,
                            DisparityStats* stats = nullptr);

Expected<DepthImage> ReadKinectRawDisparityPgm(const std::string& path, const KinectDisparityCalibration& calibration,
                                               DisparityStats* stats = nullptr);

// One line of associations.txt (README §2):
// rgb_ts rgb_file depth_ts depth_file gt_ts tx ty tz qx qy qz qw
// The pose is the RGB optical centre in the mocap world frame (z up); camera frame
// x right, y down, z forward.
struct TumFrame {
  double rgb_stamp_s = 0.0;
  std::string rgb_file;  // relative to the dataset folder
  double depth_stamp_s = 0.0;
  std::string depth_file;
  double gt_stamp_s = 0.0;
  double tx_m = 0.0, ty_m = 0.0, tz_m = 0.0;
  double qx = 0.0, qy = 0.0, qz = 0.0, qw = 1.0;
};

// Stamps of associations.txt: seconds since the Unix epoch (TUM writes 1.3e9). The
// rules are relative to the previous frame, never to the wall clock (the recordings
// are years old): a depth stamp must be later than the previous line's, by at most
// kTumMaxFrameStepS (one whole TUM sequence lasts minutes), and below kTumMaxStampS.
inline constexpr double kTumMaxFrameStepS = 3600.0;
inline constexpr double kTumMaxStampS = 4294967296.0;  // 2^32 s (year 2106), as for CARMEN logs

// '#' lines and blank lines are skipped; any other line must have the 12 fields,
// finite numbers and a quaternion of norm 1 ± 1e-3 (kParse), stamps >= 0 and below
// kTumMaxStampS (kOutOfRange), and depth stamps that increase from line to line by
// at most kTumMaxFrameStepS (kInconsistent when they repeat or go back, kOutOfRange
// for a larger step). Every message names `source` and the line number.
Expected<std::vector<TumFrame>> ParseTumAssociations(std::string_view text, std::string_view source);
Expected<std::vector<TumFrame>> ReadTumAssociations(const std::string& path);

// The camera pose reduced to the plane: position (tx, ty) and the yaw of the
// optical axis projected on the ground plane. kOutOfRange when the axis is within
// ~6° of vertical (horizontal component below 0.1), where that yaw is meaningless.
Expected<Pose2> TumGroundPose(const TumFrame& frame);

// camera.yaml (README §2): top-level fx, fy, cx, cy (required), image_width,
// image_height and depth_scale (optional: 640, 480, 5000); the principal point must
// lie in the image (0 <= cx <= width, 0 <= cy <= height: kInconsistent). A plain line scan, not
// a YAML parser: a key counts only at column 0, so the indented ros_default block
// is not read.
struct TumCamera {
  PinholeIntrinsics intrinsics;
  ImageSize size = kKinectImageSize;
  double depth_scale = 5000.0;
};
Expected<TumCamera> ParseTumCameraYaml(std::string_view text, std::string_view source);
Expected<TumCamera> ReadTumCameraYaml(const std::string& path);

// kinect_disparity_calibration.yaml (README §3): top-level depth_param1,
// depth_param2 (required), no_reading_value, max_depth_m (optional), and the
// depth camera's fx, fy, cx, cy from the indented block under depth_camera:.
struct KinectCalibrationFile {
  KinectDisparityCalibration disparity;
  PinholeIntrinsics depth_intrinsics;
};
Expected<KinectCalibrationFile> ParseKinectCalibrationYaml(std::string_view text, std::string_view source);
Expected<KinectCalibrationFile> ReadKinectCalibrationYaml(const std::string& path);

}  // namespace tessera
