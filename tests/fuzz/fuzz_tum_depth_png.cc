// libFuzzer target for the TUM depth PNG decoder (components/DepthImageIo.h,
// DecodeTumDepthPng). The expected size is small (16 x 12) so that mutated inputs
// reach the decoder; the checks before decoding do not depend on it. Beyond "no
// crash, no sanitizer report" it checks the decoder's promises: an accepted image
// has the expected size and only finite depths >= 0 (0 = no data).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "components/DepthImageIo.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const tessera::ImageSize expected{16, 12};
  const auto decoded = tessera::DecodeTumDepthPng(std::span<const uint8_t>(data, size), "fuzz", 5000.0, expected);
  if (!decoded.ok()) {
    if (decoded.error().message.empty()) std::abort();
    return 0;
  }
  if (decoded->width != expected.width || decoded->height != expected.height) std::abort();
  if (decoded->depth_m.size() != static_cast<size_t>(expected.width * expected.height)) std::abort();
  for (float d : decoded->depth_m)
    if (!std::isfinite(d) || d < 0.0f) std::abort();
  return 0;
}
