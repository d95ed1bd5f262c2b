// libFuzzer target for the TUM camera.yaml parser (components/DepthImageIo.h,
// ParseTumCameraYaml), followed by what `tessera depth` does next with an accepted
// camera: the column-to-beam resampling of components/DepthScan.h.
// Beyond "no crash, no sanitizer report" it checks the parser's promises: a refusal
// names the source; an accepted camera has valid intrinsics (finite, focal lengths
// > 0), a size in 1..16384 px with the principal point inside it, and a finite
// depth_scale > 0; the scanner built from it is either refused with a message or
// has a valid beam geometry.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "components/DepthImageIo.h"
#include "components/DepthScan.h"

namespace {

void Require(bool condition) {
  if (!condition) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto parsed = tessera::ParseTumCameraYaml(text, "camera.yaml");
  if (!parsed) {
    Require(parsed.error().message.rfind("camera.yaml", 0) == 0);
    return 0;
  }
  const tessera::TumCamera& cam = *parsed;
  const tessera::PinholeIntrinsics& k = cam.intrinsics;
  Require(k.validate().ok());
  Require(cam.size.width >= 1 && cam.size.width <= 16384 && cam.size.height >= 1 && cam.size.height <= 16384);
  Require(k.cx_px >= 0.0 && k.cx_px <= cam.size.width && k.cy_px >= 0.0 && k.cy_px <= cam.size.height);
  Require(std::isfinite(cam.depth_scale) && cam.depth_scale > 0.0);
  const auto scanner =
      tessera::DepthScanner::Create(cam.size.width, cam.size.height, cam.intrinsics, tessera::DepthScanOptions{});
  if (!scanner) {
    Require(!scanner.error().message.empty());
    return 0;
  }
  Require(scanner->geometry().validate().ok());
  Require(scanner->firstRow() >= 0 && scanner->firstRow() <= scanner->lastRow() &&
          scanner->lastRow() < cam.size.height);
  return 0;
}
