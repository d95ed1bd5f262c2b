#pragma once
// /tiles/{z}/{x}/{y}.png: one tile of TilePyramid::FitAligned(source.bounds()),
// from the tile cache or rendered (one readLevel call, docs/tiles.md). Strong ETag
// (a hash of the PNG) and If-None-Match -> 304 without a body; outside the pyramid
// -> 404. One render per tile at a time: concurrent misses of the same tile (a hot
// tile just invalidated) wait for the first render instead of repeating it.
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string_view>
#include <unordered_map>

#include "gateway/HttpServer.h"
#include "gateway/MapSource.h"
#include "gateway/TileCache.h"
#include "gateway/TilePyramid.h"
#include "gateway/http/MapSync.h"
#include "gateway/http/RequestCounters.h"
#include "gateway/http/Response.h"

namespace tessera::http {

class TileEndpoint {
 public:
  // All must outlive this.
  TileEndpoint(const HttpServerOptions& options, const MapSource& source, TileCache& cache, MapSync& sync,
               RequestCounters& counters)
      : options_(options), source_(source), cache_(cache), sync_(sync), counters_(counters) {}

  // The tile z/x/y (already parsed from the path); if_none_match may be null.
  Response get(int z, int x, int y, BlockReduction reduction, std::string_view if_none_match);

 private:
  struct RenderResult {
    std::shared_ptr<const CachedTile> tile;
    std::optional<Response> failure;  // when tile is null
  };
  // A render in progress, which concurrent misses of its key join.
  struct Flight {
    std::mutex mu;
    std::condition_variable cv;
    uint64_t version = 0;  // the map version the render started from
    bool done = false;
    std::shared_ptr<const CachedTile> tile;
    std::optional<Response> error;
  };
  RenderResult renderOnce(const TileKey& key, const TilePyramid& p, uint64_t version);
  RenderResult render(const TileKey& key, const TilePyramid& p, uint64_t version);

  const HttpServerOptions& options_;
  const MapSource& source_;
  TileCache& cache_;
  MapSync& sync_;
  RequestCounters& counters_;
  std::mutex flights_mu_;
  std::unordered_map<TileKey, std::shared_ptr<Flight>, TileKeyHash> flights_;
};

// If-None-Match: "*" or a comma-separated list of entity tags (weak comparison, as
// RFC 9110 asks for GET: a W/ prefix is ignored).
bool EtagMatches(std::string_view header, std::string_view etag);

}  // namespace tessera::http
