#pragma once
// The one place that polls the MapSource for changes: brings the tile cache, and
// the WebSocket clients' pending changes, up to the source's current version, and
// keeps the pyramid as of that version. Cheap when nothing changed: one version()
// call. Called by every tile and status request and by the background poller.
#include <atomic>
#include <cstdint>
#include <mutex>
#include <optional>

#include "gateway/MapSource.h"
#include "gateway/TileCache.h"
#include "gateway/TilePyramid.h"

namespace tessera::http {

class WebSocketFeed;

class MapSync {
 public:
  // All three must outlive this.
  MapSync(const MapSource& source, TileCache& cache, WebSocketFeed& feed)
      : source_(source), cache_(cache), feed_(feed) {}

  // Syncs; returns the pyramid as of the synced version.
  TilePyramid sync();
  // The version the last sync reached (read apart from sync: see TileCache.h on
  // why a render takes it before reading the map).
  uint64_t version() const { return synced_version_.load(); }
  // Runs f(pyramid, version) with no sync in between (a new WebSocket client
  // registers inside, so that every change after its hello reaches it). The pyramid
  // is that of an empty map before the first sync.
  template <typename F>
  void withSynced(F&& f) {
    std::lock_guard lock(mu_);
    f(pyramid_.value_or(TilePyramid::FitAligned({})), synced_version_.load());
  }

 private:
  const MapSource& source_;
  TileCache& cache_;
  WebSocketFeed& feed_;
  std::mutex mu_;  // guards pyramid_ and the sync itself
  std::atomic<uint64_t> synced_version_{0};
  std::optional<TilePyramid> pyramid_;  // as of synced_version_
};

}  // namespace tessera::http
