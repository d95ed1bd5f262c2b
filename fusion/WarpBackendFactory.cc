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
                                         WarpBackendKind::kCpu, WarpBackendKind::kGl,
                                         WarpBackendKind::kGlTexture};
}  // namespace

std::string_view ToString(WarpBackendKind kind) {
  switch (kind) {
    case WarpBackendKind::kExact: return "exact";
    case WarpBackendKind::kSampling: return "sampling";
    case WarpBackendKind::kLine: return "line";
    case WarpBackendKind::kCpu: return "cpu";
    case WarpBackendKind::kGl: return "gl";
    case WarpBackendKind::kGlTexture: return "gl-texture";
  }
  return "unknown";
}

Expected<WarpBackendKind> ParseWarpBackendKind(std::string_view name) {
  for (WarpBackendKind k : kAllKinds)
    if (ToString(k) == name) return k;
  return MakeError(ErrorKind::kInvalidArgument,
                   "unknown warp backend '" + std::string(name) + "' (expected exact, sampling, line, cpu, gl or gl-texture)");
}

std::vector<WarpBackendKind> AllWarpBackendKinds() { return {std::begin(kAllKinds), std::end(kAllKinds)}; }

bool IsGlBackend(WarpBackendKind kind) { return kind == WarpBackendKind::kGl || kind == WarpBackendKind::kGlTexture; }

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
    case WarpBackendKind::kGl:
    case WarpBackendKind::kGlTexture: {
      // Its own EGL context (hardware device first, llvmpipe otherwise); kEnvironment
      // when there is no EGL device at all, which the suite reports as a skip.
      GlWarpOptions o;
      o.filter = kind == WarpBackendKind::kGl ? GlFilter::kBox : GlFilter::kTexture;
      o.grid_clamp = settings.gl_grid_clamp;
      o.batch_kernel = settings.gl_batch_kernel;
      o.clamp_log_odds = settings.gl_clamp_log_odds;
      auto gl = GlWarp::Create(EglContextOptions{}, o);
      if (!gl) return gl.error();
      return std::unique_ptr<WarpBackend>(std::move(*gl));
    }
  }
  return MakeError(ErrorKind::kInvalidArgument, "unknown warp backend kind");
}

}  // namespace tessera
