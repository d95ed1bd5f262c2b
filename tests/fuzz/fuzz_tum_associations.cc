// libFuzzer target for the TUM RGB-D associations.txt parser (components/DepthImageIo.h,
// ParseTumAssociations) and the ground pose taken from each frame (TumGroundPose).
// Beyond "no crash, no sanitizer report" it checks the parser's promises: a refusal
// names the source and a line; an accepted file holds only finite numbers, unit
// quaternions, stamps in [0, kTumMaxStampS[, file names without whitespace, and depth
// stamps that increase by at most kTumMaxFrameStepS; a ground pose, when there is
// one, is finite.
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

bool HasWhitespace(const std::string& s) {
  for (char c : s)
    if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f') return true;
  return false;
}

void CheckStamp(double stamp_s) { Require(std::isfinite(stamp_s) && stamp_s >= 0.0 && stamp_s < tessera::kTumMaxStampS); }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto parsed = tessera::ParseTumAssociations(text, "fuzz.txt");
  if (!parsed) {
    Require(parsed.error().message.rfind("fuzz.txt:", 0) == 0);
    return 0;
  }
  const tessera::TumFrame* previous = nullptr;
  for (const tessera::TumFrame& f : *parsed) {
    CheckStamp(f.rgb_stamp_s);
    CheckStamp(f.depth_stamp_s);
    CheckStamp(f.gt_stamp_s);
    Require(!f.rgb_file.empty() && !f.depth_file.empty() && !HasWhitespace(f.rgb_file) && !HasWhitespace(f.depth_file));
    for (double v : {f.tx_m, f.ty_m, f.tz_m, f.qx, f.qy, f.qz, f.qw}) Require(std::isfinite(v));
    const double norm = std::sqrt(f.qx * f.qx + f.qy * f.qy + f.qz * f.qz + f.qw * f.qw);
    Require(std::abs(norm - 1.0) <= 1e-3);
    if (previous != nullptr)
      Require(f.depth_stamp_s > previous->depth_stamp_s &&
              f.depth_stamp_s - previous->depth_stamp_s <= tessera::kTumMaxFrameStepS);
    previous = &f;
    const auto pose = tessera::TumGroundPose(f);
    if (pose)
      Require(std::isfinite(pose->x_m) && std::isfinite(pose->y_m) && std::isfinite(pose->yaw_rad) &&
              std::abs(pose->yaw_rad) <= M_PI);
    else
      Require(!pose.error().message.empty());
  }
  return 0;
}
