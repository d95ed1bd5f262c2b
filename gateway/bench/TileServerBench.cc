// A gateway-like tile server for load benchmarks (deploy/bench/tiles_wrk.sh): an
// HttpServer over a WorldGridMapSource that a background thread updates at a fixed
// rate, as a live map would be. Runs until SIGINT/SIGTERM or --seconds.
//
//   tessera_tile_bench --port 8090 --side-cells 2048 --update-hz 10 [--cache-mb 64]
//
// Prints one line "listening port=P max_zoom=Z" once serving (the script waits for it).
#include <csignal>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include "gateway/HttpServer.h"
#include "gateway/TilePyramid.h"
#include "gateway/WorldGridMapSource.h"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

// A deterministic "building": walls every 64 cells with doors, free space between.
float Cell(int64_t x, int64_t y) {
  const bool wall = (x % 64 == 0 || y % 64 == 0) && !((x % 64 == 0 && y % 64 > 28 && y % 64 < 36) ||
                                                       (y % 64 == 0 && x % 64 > 28 && x % 64 < 36));
  return wall ? 4.0f : -2.0f;
}
}  // namespace

int main(int argc, char** argv) {
  int port = 8090, side = 2048, threads = 16;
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
  tessera::WorldGridMapSource source(0.05);
  source.apply({0, 0, side, side}, [&](tessera::WorldGrid& g) {
    for (int64_t y = 0; y < side; ++y)
      for (int64_t x = 0; x < side; ++x) g.add(x, y, Cell(x, y), 20.0f);
  });
  tessera::HttpServerOptions o;
  o.port = port;
  o.num_threads = threads;
  o.tile_cache.max_bytes = static_cast<size_t>(cache_mb * 1024 * 1024);
  auto server = tessera::HttpServer::Start(o, source);
  if (!server) {
    std::fprintf(stderr, "%s\n", server.error().ToString().c_str());
    return 1;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::printf("listening port=%d max_zoom=%d\n", (*server)->port(),
              tessera::TilePyramid::FitAligned(source.bounds()).maxZoom());
  std::fflush(stdout);
  // The live stream: a "robot" sweeping the map, one 64 x 64 scan patch per update.
  std::thread updater([&] {
    const auto period = std::chrono::duration<double>(1.0 / std::max(hz, 0.001));
    auto next = std::chrono::steady_clock::now();
    for (int64_t i = 0; !g_stop; ++i) {
      const int64_t cx = (i * 37) % (side - 64), cy = (i * 53) % (side - 64);
      source.apply({cx, cy, cx + 64, cy + 64}, [&](tessera::WorldGrid& g) {
        for (int64_t y = cy; y < cy + 64; ++y)
          for (int64_t x = cx; x < cx + 64; ++x) g.add(x, y, Cell(x, y) > 0 ? 0.4f : -0.4f, 20.0f);
      });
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
              static_cast<unsigned long long>(cs.misses), static_cast<unsigned long long>(source.version()));
  return 0;
}
