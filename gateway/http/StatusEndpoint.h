#pragma once
// /api/status, application/json: "gateway" (counters, uptime_s), "pyramid"
// (PyramidJson), "map" (version, bounds_m = observed bounds [min_x, min_y, max_x,
// max_y] in metres or null), "tile_cache", "websocket", plus the MapSource's keys.
// Where the source names one of ours, the server's fields stand and the source's
// other fields join that object.
#include <chrono>

#include <nlohmann/json.hpp>

#include "gateway/HttpServer.h"
#include "gateway/MapSource.h"
#include "gateway/TileCache.h"
#include "gateway/http/MapSync.h"
#include "gateway/http/RequestCounters.h"
#include "gateway/http/Response.h"
#include "gateway/http/WebSocketFeed.h"

namespace tessera::http {

class StatusEndpoint {
 public:
  // All must outlive this; `started` is the server's start (uptime_s).
  StatusEndpoint(const HttpServerOptions& options, const MapSource& source, const TileCache& cache, MapSync& sync,
                 const RequestCounters& counters, const WebSocketFeed& feed,
                 std::chrono::steady_clock::time_point started)
      : options_(options), source_(source), cache_(cache), sync_(sync), counters_(counters), feed_(feed),
        started_(started) {}

  Response get();

 private:
  nlohmann::json gatewayJson() const;

  const HttpServerOptions& options_;
  const MapSource& source_;
  const TileCache& cache_;
  MapSync& sync_;
  const RequestCounters& counters_;
  const WebSocketFeed& feed_;
  const std::chrono::steady_clock::time_point started_;
};

// Merges the source's status into `j`: keys of its own join; where it names one of
// ours, ours stand and its object's fields join ours; a non-object goes in "source".
void MergeSourceStatus(nlohmann::json& j, const nlohmann::json& extra);

}  // namespace tessera::http
