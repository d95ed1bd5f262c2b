#pragma once
// /api/status, application/json: "gateway" (counters, uptime_s), "pyramid"
// (PyramidJson), "map" (version, bounds_m = observed bounds [min_x, min_y, max_x,
// max_y] in metres or null), "tile_cache", "websocket", plus the MapSource's keys.
// Where the source names one of ours, the server's fields stand and the source's
// other fields join that object. Every wall-clock stamp gets its age beside it
// (AddStampAges); ?pretty indents the answer for people (docs/gateway.md).
#include <chrono>
#include <cstdint>
#include <string_view>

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

  // `query`: the request's query string (?pretty).
  Response get(std::string_view query);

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

// Beside every key `NAME_ns` (at any depth) whose value is a wall-clock stamp (an
// integer after 2001, in ns since the Unix epoch), adds `NAME_age_s`: seconds from
// it to now_unix_ns, so people and scripts need no clock arithmetic. A zero stamp
// (never happened) gets a null age. An existing `NAME_age_s` stands.
void AddStampAges(nlohmann::json& j, int64_t now_unix_ns);

// ?pretty, ?pretty=1 or ?pretty=true among the query's parameters (not =0, =false).
bool PrettyParam(std::string_view query);

}  // namespace tessera::http
