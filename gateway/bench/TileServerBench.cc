// The tile server under load, as `tessera gateway` serves it (deploy/bench/tiles_wrk.sh,
// docs/gateway.md): an HttpServer over the wavelet world map (gateway/WorldMap.h),
// fed as app/GatewayCommand.cc feeds it, tessera/map_update samples through MapFeed,
// by a fusion-side grid that a background thread updates at a fixed rate, as a live
// robot would. No DDS: the samples go from encoder to feed in process. Runs until
// SIGINT/SIGTERM or --seconds.
//
//   tessera_tile_bench --port 8090 --side-cells 2048 --update-hz 10 [--cache-mb 64]
//                      [--threads 4] [--seconds S]
//
// Prints one line "listening port=P max_zoom=Z" once serving (the script waits for
// it), and "served tiles=... cache_hits=... cache_misses=... map_version=..." at the end.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "MapUpdatePubSubTypes.h"
#include "core/MapUpdate.h"
#include "core/WorldGrid.h"
#include "dds/MapUpdateCodec.h"
#include "gateway/HttpServer.h"
#include "gateway/MapFeed.h"
#include "gateway/TilePyramid.h"
#include "gateway/WorldMap.h"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

// A deterministic "building": walls every 64 cells with doors, free space between.
float Cell(int64_t x, int64_t y) {
  const bool wall = (x % 64 == 0 || y % 64 == 0) && !((x % 64 == 0 && y % 64 > 28 && y % 64 < 36) ||
                                                       (y % 64 == 0 && x % 64 > 28 && x % 64 < 36));
  return wall ? 4.0f : -2.0f;
}

// Fusion's side of tessera/map_update: a clamped grid, and the deltas of its changed
// chunks published as fusion publishes them (at most kChunksPerSample chunks a
// sample, fusion's kMaxChunksPerMapUpdate), encoded to the wire type and handed to
// the gateway's feed as its DataReader loop would.
class Fusion {
 public:
  static constexpr size_t kChunksPerSample = 64;

  Fusion(const tessera::WorldMapOptions& map, tessera::MapFeed& feed) : grid_(map.cell_m), feed_(feed) {
    update_.session_id = 0x7e55e2a0b3c4d5e6ull;
    update_.cell_m = map.cell_m;
    update_.clamp_log_odds = map.clamp_log_odds;
  }
  tessera::WorldGrid& grid() { return grid_; }
  float clamp() const { return update_.clamp_log_odds; }

  // The grid's changed chunks, as samples; then the feed's status (as the command
  // does after each batch it takes).
  void publish() {
    for (const tessera::ChunkKey& k : grid_.takeDirty()) {
      tessera::ChunkDelta d;
      if (!tracker_.diff(k, grid_.findChunk(k)->data(), ++revision_, d)) continue;
      update_.chunks.push_back(std::move(d));
      if (update_.chunks.size() == kChunksPerSample) send();
    }
    if (!update_.chunks.empty()) send();
    feed_.publishStatus();
  }

 private:
  void send() {
    update_.sequence = ++sequence_;
    update_.stamp_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                           std::chrono::system_clock::now().time_since_epoch())
                           .count();
    tessera::EncodeMapUpdate(update_, wire_);
    if (auto r = feed_.onMapUpdate(wire_); !r) std::fprintf(stderr, "rejected: %s\n", r.error().ToString().c_str());
    update_.chunks.clear();
  }

  tessera::WorldGrid grid_;
  tessera::MapDeltaTracker tracker_;
  tessera::MapFeed& feed_;
  tessera::MapUpdate update_;
  tessera::msg::MapUpdate wire_;
  uint64_t sequence_ = 0, revision_ = 0;
};
}  // namespace

int main(int argc, char** argv) {
  int port = 8090, side = 2048, threads = tessera::HttpServerOptions{}.num_threads;
  double hz = 10, seconds = 0, cache_mb = 64;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    const char* v = argv[i + 1];
    if (k == "--port") port = std::atoi(v);
    else if (k == "--side-cells") side = std::atoi(v);
    else if (k == "--update-hz") hz = std::atof(v);
    else if (k == "--seconds") seconds = std::atof(v);
    else if (k == "--cache-mb") cache_mb = std::atof(v);
    else if (k == "--threads") threads = std::atoi(v);
    else {
      std::fprintf(stderr, "unknown option %s\n", k.c_str());
      return 2;
    }
  }
  // The gateway's defaults (tessera gateway without options): WorldMap, MapFeed.
  const tessera::WorldMapOptions map_options;
  tessera::WorldMap map(map_options, tessera::SeedMode::kFromGrid);
  tessera::MapFeedOptions feed_options;
  feed_options.cell_m = map_options.cell_m;
  tessera::MapFeed feed(map, feed_options);
  Fusion fusion(map_options, feed);
  for (int64_t y = 0; y < side; ++y)
    for (int64_t x = 0; x < side; ++x) fusion.grid().add(x, y, Cell(x, y), fusion.clamp());
  fusion.publish();

  tessera::HttpServerOptions o;
  o.port = port;
  o.num_threads = threads;
  o.tile_cache.max_bytes = static_cast<size_t>(cache_mb * 1024 * 1024);
  auto server = tessera::HttpServer::Start(o, map);
  if (!server) {
    std::fprintf(stderr, "%s\n", server.error().ToString().c_str());
    return 1;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::printf("listening port=%d max_zoom=%d\n", (*server)->port(),
              tessera::TilePyramid::FitAligned(map.bounds()).maxZoom());
  std::fflush(stdout);
  // The live stream: a "robot" sweeping the map, one 64 x 64 scan patch per update.
  std::thread updater([&] {
    const auto period = std::chrono::duration<double>(1.0 / std::max(hz, 0.001));
    auto next = std::chrono::steady_clock::now();
    for (int64_t i = 0; !g_stop; ++i) {
      const int64_t cx = (i * 37) % (side - 64), cy = (i * 53) % (side - 64);
      for (int64_t y = cy; y < cy + 64; ++y)
        for (int64_t x = cx; x < cx + 64; ++x) fusion.grid().add(x, y, Cell(x, y) > 0 ? 0.4f : -0.4f, fusion.clamp());
      fusion.publish();
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
      std::this_thread::sleep_until(next);
    }
  });
  const auto t0 = std::chrono::steady_clock::now();
  while (!g_stop && (seconds <= 0 || std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(seconds)))
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  g_stop = true;
  updater.join();
  const auto c = (*server)->counters();
  const auto cs = (*server)->tileCacheStats();
  std::printf("served tiles=%llu cache_hits=%llu cache_misses=%llu map_version=%llu\n",
              static_cast<unsigned long long>(c.tiles_served), static_cast<unsigned long long>(cs.hits),
              static_cast<unsigned long long>(cs.misses), static_cast<unsigned long long>(map.version()));
  return 0;
}
