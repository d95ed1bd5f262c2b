// libFuzzer target for the raw Kinect disparity PGM parser (components/DepthImageIo.h).
// Beyond "no crash, no sanitizer report", it checks the parser's promises: an
// accepted frame has the declared size within bounds and samples within maxval, and
// converting it to depth gives only no-data (0) or finite depths in ]0, max_depth].
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "components/DepthImageIo.h"

namespace {

void Require(bool condition) {
  if (!condition) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto parsed = tessera::ParseKinectRawPgm(std::span<const uint8_t>(data, size));
  if (!parsed.ok()) {
    Require(!parsed.error().message.empty());
    return 0;
  }
  const tessera::KinectRawFrame& f = *parsed;
  Require(f.width >= 1 && f.width <= tessera::kMaxRawPgmSidePx && f.height >= 1 && f.height <= tessera::kMaxRawPgmSidePx);
  Require(f.maxval >= 256 && f.maxval <= 65535);
  Require(f.samples.size() == static_cast<size_t>(f.width) * static_cast<size_t>(f.height));
  Require(size >= 2 * f.samples.size());
  for (uint16_t s : f.samples) Require(s <= f.maxval);
  const tessera::KinectDisparityCalibration calibration;
  tessera::DisparityStats stats;
  const tessera::DepthImage depth = tessera::DisparityToDepth(f, calibration, &stats);
  Require(depth.validate().ok());
  int64_t zeros = 0;
  for (float z : depth.depth_m) {
    Require(std::isfinite(z) && z >= 0.0f && z <= calibration.max_depth_m);
    zeros += z == 0.0f;
  }
  Require(zeros == stats.no_reading + stats.out_of_domain);
  return 0;
}
