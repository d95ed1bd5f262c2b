#include "fusion/FusionLanes.h"

#include <algorithm>
#include <thread>

#include "fusion/CpuWarp.h"

namespace tessera {

Expected<std::vector<std::unique_ptr<WarpBackend>>> MakeFusionLanes(WarpBackendKind kind, int lanes, const WarpBackendSettings& settings) {
  const int hw = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const int n = IsGlBackend(kind) ? 1 : (lanes > 0 ? lanes : hw);
  std::vector<std::unique_ptr<WarpBackend>> backends;
  // One set of direction tables per beam geometry for every lane.
  const auto directions = std::make_shared<cpu::BeamDirectionCache>();
  for (int i = 0; i < n; ++i) {
    if (kind == WarpBackendKind::kCpu && n > 1) {
      CpuWarpOptions co;
      co.thread_count = 1;
      co.simd = settings.cpu_simd;
      co.directions = directions;
      if (auto s = co.validate(); !s) return s.error();
      backends.push_back(std::make_unique<CpuWarp>(co));
      continue;
    }
    auto backend = MakeWarpBackend(kind, settings);
    if (!backend) return backend.error();
    backends.push_back(std::move(*backend));
  }
  return backends;
}

}  // namespace tessera
