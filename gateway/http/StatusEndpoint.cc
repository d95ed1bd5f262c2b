#include "gateway/http/StatusEndpoint.h"

#include <algorithm>
#include <string>
#include <vector>

#include "core/Clock.h"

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

namespace {
// 2001-09-09 in ns since the Unix epoch: below it, an `_ns` value is a duration or a
// count, not a stamp of this century.
constexpr int64_t kStampFloorNs = 1'000'000'000'000'000'000;
constexpr std::string_view kNs = "_ns";
}  // namespace

void AddStampAges(nlohmann::json& j, int64_t now_unix_ns) {
  if (j.is_array()) {
    for (auto& e : j) AddStampAges(e, now_unix_ns);
    return;
  }
  if (!j.is_object()) return;
  std::vector<std::pair<std::string, nlohmann::json>> ages;
  for (auto& [key, value] : j.items()) {
    if (value.is_structured()) {
      AddStampAges(value, now_unix_ns);
      continue;
    }
    if (!value.is_number_integer() || key.size() <= kNs.size() || !key.ends_with(kNs)) continue;
    const int64_t stamp = value.get<int64_t>();
    if (stamp != 0 && stamp < kStampFloorNs) continue;
    const std::string age_key = key.substr(0, key.size() - kNs.size()) + "_age_s";
    ages.emplace_back(age_key, stamp == 0 ? nlohmann::json(nullptr)
                                          : nlohmann::json(static_cast<double>(now_unix_ns - stamp) * 1e-9));
  }
  for (auto& [key, age] : ages)
    if (!j.contains(key)) j[key] = std::move(age);
}

bool PrettyParam(std::string_view query) {
  while (!query.empty()) {
    const size_t amp = query.find('&');
    const std::string_view kv = query.substr(0, amp);
    if (kv == "pretty" || kv == "pretty=1" || kv == "pretty=true") return true;
    if (amp == std::string_view::npos) break;
    query.remove_prefix(amp + 1);
  }
  return false;
}

Response StatusEndpoint::get(std::string_view query) {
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
  AddStampAges(j, WallClockNs());
  Response r;
  r.content_type = "application/json";
  // replace: a source string with bad UTF-8 must not fail the whole status.
  r.body = j.dump(PrettyParam(query) ? 2 : -1, ' ', false, json::error_handler_t::replace);
  if (PrettyParam(query)) r.body += '\n';
  return r;
}

}  // namespace tessera::http
