#include "gateway/http/StatusEndpoint.h"

#include <algorithm>

#include "gateway/http/PyramidJson.h"

namespace tessera::http {

nlohmann::json StatusEndpoint::gatewayJson() const {
  const double uptime = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  return {{"requests", counters_.requests.load()},
          {"tiles_served", counters_.tiles_served.load()},
          {"not_modified", counters_.counted(304)},
          {"bad_requests", counters_.counted(400)},
          {"unauthorized", counters_.counted(401)},
          {"not_found", counters_.counted(404)},
          {"method_not_allowed", counters_.counted(405)},
          {"too_large", counters_.counted(413)},
          {"too_many_headers", counters_.counted(431)},
          {"unavailable", counters_.counted(503)},
          {"internal_errors", counters_.counted(500)},
          {"odd_paths", counters_.odd_paths.load()},
          {"rejected_before_routing", counters_.rejected_before_routing.load()},
          {"connections_open", std::max(counters_.connections_open.load(), 0)},
          {"connections_refused", counters_.connections_refused.load()},
          {"exports", counters_.exports.load()},
          {"uptime_s", uptime}};
}

void MergeSourceStatus(nlohmann::json& j, const nlohmann::json& extra) {
  if (extra.is_object()) {
    // The source adds keys; where it names one of ours, ours stand (they describe
    // what this server serves) and its object fields join ours.
    for (auto& [key, value] : extra.items()) {
      if (!j.contains(key)) {
        j[key] = value;
      } else if (j[key].is_object() && value.is_object()) {
        for (auto& [k2, v2] : value.items()) {
          if (!j[key].contains(k2)) j[key][k2] = v2;
        }
      }
    }
  } else if (!extra.is_null()) {
    j["source"] = extra;
  }
}

Response StatusEndpoint::get() {
  using nlohmann::json;
  const TilePyramid p = sync_.sync();
  const double cell_m = source_.cellSize();
  const CellBounds bounds = source_.bounds();
  json j;
  j["gateway"] = gatewayJson();
  j["pyramid"] = PyramidJson(p, cell_m);
  j["map"] = {{"version", source_.version()}};
  j["map"]["bounds_m"] = bounds.empty() ? json(nullptr)
                                        : json{bounds.min_x * cell_m, bounds.min_y * cell_m, bounds.max_x * cell_m,
                                               bounds.max_y * cell_m};
  const TileCacheStats cs = cache_.stats();
  j["tile_cache"] = {{"hits", cs.hits},       {"misses", cs.misses},     {"entries", cs.entries},
                     {"bytes", cs.bytes},     {"max_bytes", options_.tile_cache.max_bytes},
                     {"evictions", cs.evictions}, {"invalidations", cs.invalidations}};
  j["websocket"] = {{"clients", std::max(feed_.admitted(), 0)},
                    {"messages", feed_.messages()},
                    {"dropped", feed_.dropped()},
                    {"refused", feed_.refused()}};
  MergeSourceStatus(j, source_.status());
  Response r;
  r.content_type = "application/json";
  // replace: a source string with bad UTF-8 must not fail the whole status.
  r.body = j.dump(-1, ' ', false, json::error_handler_t::replace);
  return r;
}

}  // namespace tessera::http
