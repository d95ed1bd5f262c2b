#include "fusion/WarpBackendFactory.h"

#include <string>

#include "fusion/ExactOverlayWarp.h"
#include "fusion/CpuWarp.h"
#include "fusion/GlWarp.h"
#include "fusion/LineWarp.h"
#include "fusion/SamplingWarp.h"

namespace tessera {

namespace {
constexpr WarpBackendKind kAllKinds[] = {WarpBackendKind::kExact, WarpBackendKind::kSampling, WarpBackendKind::kLine,
                                         WarpBackendKind::kCpu, WarpBackendKind::kGl};
}  // namespace

std::string_view ToString(WarpBackendKind kind) {
  switch (kind) {
    case WarpBackendKind::kExact: return "exact";
    case WarpBackendKind::kSampling: return "sampling";
    case WarpBackendKind::kLine: return "line";
    case WarpBackendKind::kCpu: return "cpu";
    case WarpBackendKind::kGl: return "gl";
  }
  return "unknown";
}

Expected<WarpBackendKind> ParseWarpBackendKind(std::string_view name) {
  for (WarpBackendKind k : kAllKinds)
    if (ToString(k) == name) return k;
  return MakeError(ErrorKind::kInvalidArgument,
                   "unknown warp backend '" + std::string(name) + "' (expected exact, sampling, line, cpu or gl)");
}

std::vector<WarpBackendKind> AllWarpBackendKinds() { return {std::begin(kAllKinds), std::end(kAllKinds)}; }

Expected<std::unique_ptr<WarpBackend>> MakeWarpBackend(WarpBackendKind kind, const WarpBackendSettings& settings) {
  switch (kind) {
    case WarpBackendKind::kExact: return std::unique_ptr<WarpBackend>(std::make_unique<ExactOverlayWarp>());
    case WarpBackendKind::kSampling: return std::unique_ptr<WarpBackend>(std::make_unique<SamplingWarp>());
    case WarpBackendKind::kLine: return std::unique_ptr<WarpBackend>(std::make_unique<LineWarp>());
    case WarpBackendKind::kCpu: {
      CpuWarpOptions o;
      o.simd = settings.cpu_simd;
      if (auto s = o.validate(); !s) return s.error();
      return std::unique_ptr<WarpBackend>(std::make_unique<CpuWarp>(o));
    }
    case WarpBackendKind::kGl: {
      // Its own EGL context (hardware device first, llvmpipe otherwise); kEnvironment
      // when there is no EGL device at all, which the suite reports as a skip.
      auto gl = GlWarp::Create(EglContextOptions{});
      if (!gl) return gl.error();
      return std::unique_ptr<WarpBackend>(std::move(*gl));
    }
  }
  return MakeError(ErrorKind::kInvalidArgument, "unknown warp backend kind");
}

}  // namespace tessera
