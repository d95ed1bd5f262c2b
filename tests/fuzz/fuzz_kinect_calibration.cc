// libFuzzer target for the Kinect calibration parser (components/DepthImageIo.h,
// ParseKinectCalibrationYaml: kinect_disparity_calibration.yaml), followed by what
// the NYU depth source does with an accepted file: disparity to depth.
// Beyond "no crash, no sanitizer report" it checks the parser's promises: a refusal
// names the source; an accepted file has a calibration that validates and valid
// depth intrinsics; converting a frame that holds every 11-bit disparity, the
// no-reading value and the 16-bit extremes gives only no data (0) or finite depths
// in ]0, max_depth_m], with the zeros counted in the stats.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "components/DepthImageIo.h"

namespace {

void Require(bool condition) {
  if (!condition) std::abort();
}

// One frame of every disparity a Kinect v1 sends (0..2047) plus the far values a
// hostile file could hold, so each accepted calibration meets its whole domain.
const tessera::KinectRawFrame& AllDisparities() {
  static const tessera::KinectRawFrame frame = [] {
    tessera::KinectRawFrame f;
    f.width = 64;
    f.height = 33;
    f.maxval = 65535;
    for (int d = 0; d < 2048; ++d) f.samples.push_back(static_cast<uint16_t>(d));
    for (int d : {2048, 4095, 32767, 65534, 65535}) f.samples.push_back(static_cast<uint16_t>(d));
    f.samples.resize(static_cast<size_t>(f.width * f.height), 0);
    return f;
  }();
  return frame;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto parsed = tessera::ParseKinectCalibrationYaml(text, "calibration.yaml");
  if (!parsed) {
    Require(parsed.error().message.rfind("calibration.yaml", 0) == 0);
    return 0;
  }
  const tessera::KinectDisparityCalibration& c = parsed->disparity;
  Require(c.validate().ok());
  Require(parsed->depth_intrinsics.validate().ok());
  tessera::DisparityStats stats;
  const tessera::DepthImage depth = tessera::DisparityToDepth(AllDisparities(), c, &stats);
  Require(depth.validate().ok());
  int64_t zeros = 0;
  for (float z : depth.depth_m) {
    Require(std::isfinite(z) && z >= 0.0f && z <= c.max_depth_m);
    zeros += z == 0.0f;
  }
  Require(zeros == stats.no_reading + stats.out_of_domain);
  return 0;
}
