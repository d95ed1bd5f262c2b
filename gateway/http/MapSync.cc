#include "gateway/http/MapSync.h"

#include <vector>

#include "gateway/http/WebSocketFeed.h"

namespace tessera::http {

TilePyramid MapSync::sync() {
  std::lock_guard lock(mu_);
  const uint64_t from = synced_version_.load();
  if (pyramid_ && source_.version() == from) return *pyramid_;
  const MapChanges ch = source_.changesSince(from);
  const TilePyramid now = TilePyramid::FitAligned(source_.bounds());
  const bool moved = !pyramid_ || !(*pyramid_ == now) || ch.everything;
  if (moved) {
    cache_.clear(ch.version);
  } else if (!ch.regions.empty()) {
    // Many small regions: their bounding box is a cheaper, conservative stand-in.
    std::vector<CellBounds> regions = ch.regions;
    if (regions.size() > 64) {
      CellBounds all;
      for (const CellBounds& r : regions) all = Union(all, r);
      regions.assign(1, all);
    }
    cache_.invalidate(now, regions, ch.version);
  }
  if (moved || !ch.regions.empty()) feed_.notify(now, ch, moved);
  pyramid_ = now;
  synced_version_ = ch.version;
  return now;
}

}  // namespace tessera::http
