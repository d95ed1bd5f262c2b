#include "gateway/http/MetricsEndpoint.h"

#include <algorithm>
#include <map>
#include <string>

#include "gateway/Metrics.h"

namespace tessera::http {

namespace {

// The source's sample counters, from its status: top level first, then one object down.
std::map<std::string, double> SourceSamples(const nlohmann::json& st) {
  std::map<std::string, double> samples;
  const auto pick = [&](const nlohmann::json& o) {
    if (!o.is_object()) return;
    for (const char* k : {"samples_received", "samples_fused", "samples_dropped", "samples_rejected"}) {
      const auto it = o.find(k);
      if (it != o.end() && it->is_number() && !samples.count(k)) samples[k] = it->get<double>();
    }
  };
  pick(st);
  if (st.is_object())
    for (const auto& [k, v] : st.items()) pick(v);
  return samples;
}

// Per-sensor series from each sensor's "source" object in the status (fusion's copy
// of its tessera/source_status, gateway/MapFeed.cc), labelled by sensor id. A sensor
// without one adds no series; a status without a sensors array adds none.
void SensorSourceSeries(PrometheusText& m, const nlohmann::json& st) {
  if (!st.is_object()) return;
  const auto sensors = st.find("sensors");
  if (sensors == st.end() || !sensors->is_array()) return;
  struct Series {
    const char* key;
    const char* name;
    const char* help;
  };
  static constexpr Series kCounters[] = {
      {"readings_received", "tessera_sensor_source_readings_received_total",
       "Readings (scans, frames) the sensor process took from its source."},
      {"readings_published", "tessera_sensor_source_readings_published_total",
       "Readings the sensor process published as models."},
      {"readings_rejected", "tessera_sensor_source_readings_rejected_total",
       "Readings the sensor process refused as malformed or invalid."},
      {"no_transform", "tessera_sensor_source_no_transform_total",
       "Readings never fused: no pose found for their stamp within the wait."},
      {"tilted", "tessera_sensor_source_tilted_total", "Readings refused: the sensor leaned beyond the tilt limit."},
      {"late", "tessera_sensor_source_late_total", "Readings published only after waiting for their transforms."},
      {"no_camera_info", "tessera_sensor_source_no_camera_info_total",
       "Depth frames without matching camera info."},
  };
  const auto each = [&](const auto& emit) {
    for (const nlohmann::json& s : *sensors) {
      if (!s.is_object()) continue;
      const auto id = s.find("sensor_id"), src = s.find("source");
      if (id == s.end() || !id->is_string() || src == s.end() || !src->is_object()) continue;
      emit(id->get<std::string>(), *src);
    }
  };
  for (const Series& c : kCounters) {
    bool any = false;
    each([&](const std::string& id, const nlohmann::json& src) {
      const auto v = src.find(c.key);
      if (v == src.end() || !v->is_number()) return;
      if (!any) m.family(c.name, "counter", c.help);
      any = true;
      m.sample(c.name, v->get<double>(), {{"sensor", id}});
    });
  }
  // The age only once a transform was seen (before that it means nothing).
  const char* age = "tessera_sensor_source_transform_age_seconds";
  bool any = false;
  each([&](const std::string& id, const nlohmann::json& src) {
    const auto seen = src.find("transform_seen"), v = src.find("newest_transform_age_s");
    if (seen == src.end() || *seen != true || v == src.end() || !v->is_number()) return;
    if (!any) m.family(age, "gauge", "Seconds since the newest transform the sensor process received.");
    any = true;
    m.sample(age, v->get<double>(), {{"sensor", id}});
  });
}

void Counter(PrometheusText& m, const std::string& name, const std::string& type, const std::string& help,
             double value) {
  m.family(name, type, help);
  m.sample(name, value);
}

}  // namespace

Response MetricsEndpoint::get() const {
  using RC = RequestCounters;
  PrometheusText m;
  m.family("tessera_http_requests_total", "counter", "HTTP requests answered by the gateway, by status code.");
  for (size_t i = 0; i < RC::kNumCodes; ++i)
    m.sample("tessera_http_requests_total", static_cast<double>(counters_.countedAt(i)),
             {{"code", std::to_string(RC::kCodes[i])}});
  m.sample("tessera_http_requests_total", static_cast<double>(counters_.countedAt(RC::kNumCodes)), {{"code", "other"}});
  Counter(m, "tessera_http_rejected_total", "counter",
          "Requests rejected before routing (head malformed, too large, cut short or timed out; "
          "TRACE, CONNECT and unknown methods; targets that are not a path here).",
          static_cast<double>(counters_.rejected_before_routing.load()));
  Counter(m, "tessera_http_connections_open", "gauge", "HTTP and WebSocket connections open now.",
          static_cast<double>(std::max(counters_.connections_open.load(), 0)));
  Counter(m, "tessera_http_connections_refused_total", "counter",
          "Connections closed at accept because max_connections were open.",
          static_cast<double>(counters_.connections_refused.load()));
  Counter(m, "tessera_http_odd_paths_total", "counter", "Paths with .., %, \\ or // (all answered 400 or 404).",
          static_cast<double>(counters_.odd_paths.load()));
  Counter(m, "tessera_tiles_served_total", "counter", "Tiles answered 200 (cache hits included).",
          static_cast<double>(counters_.tiles_served.load()));
  Counter(m, "tessera_map_exports_total", "counter", "Whole-map exports answered 200.",
          static_cast<double>(counters_.exports.load()));
  const TileCacheStats cs = cache_.stats();
  Counter(m, "tessera_tile_cache_hits_total", "counter", "Tile requests served from the tile cache.",
          static_cast<double>(cs.hits));
  Counter(m, "tessera_tile_cache_misses_total", "counter", "Tile requests that rendered the tile.",
          static_cast<double>(cs.misses));
  Counter(m, "tessera_tile_cache_bytes", "gauge", "Encoded bytes held by the tile cache.",
          static_cast<double>(cs.bytes));
  Counter(m, "tessera_websocket_clients", "gauge", "WebSocket clients connected.",
          static_cast<double>(std::max(feed_.admitted(), 0)));
  Counter(m, "tessera_websocket_messages_total", "counter", "WebSocket messages sent.",
          static_cast<double>(feed_.messages()));
  Counter(m, "tessera_websocket_dropped_total", "counter", "WebSocket clients cut because a send failed.",
          static_cast<double>(feed_.dropped()));
  Counter(m, "tessera_websocket_refused_total", "counter",
          "WebSocket clients closed for a frame over the cap or against RFC 6455.",
          static_cast<double>(feed_.refused()));
  Counter(m, "tessera_foxglove_clients", "gauge", "Foxglove WebSocket clients connected.",
          static_cast<double>(std::max(foxglove_.admitted(), 0)));
  Counter(m, "tessera_foxglove_messages_total", "counter", "Foxglove messages sent.",
          static_cast<double>(foxglove_.messages()));
  Counter(m, "tessera_foxglove_dropped_total", "counter", "Foxglove clients cut because a send failed.",
          static_cast<double>(foxglove_.dropped()));
  Counter(m, "tessera_foxglove_refused_total", "counter",
          "Foxglove clients closed for a frame over the cap or against RFC 6455.",
          static_cast<double>(foxglove_.refused()));
  Counter(m, "tessera_foxglove_bad_messages_total", "counter",
          "Foxglove client messages malformed, of an unsupported op, or binary.",
          static_cast<double>(foxglove_.badMessages()));
  Counter(m, "tessera_map_version", "gauge", "The map source's version.", static_cast<double>(source_.version()));
  m.family("tessera_http_request_duration_seconds", "histogram", "Time to answer a request (routed ones).");
  m.histogram("tessera_http_request_duration_seconds", counters_.latency.snapshot());
  const nlohmann::json status = source_.status();
  for (const auto& [k, v] : SourceSamples(status)) {
    const std::string name = "tessera_" + k + "_total";
    Counter(m, name, "counter", "The map source's " + k + " (from its status).", v);
  }
  SensorSourceSeries(m, status);
  Response r;
  r.content_type = "text/plain; version=0.0.4; charset=utf-8";
  r.body = m.text();
  return r;
}

}  // namespace tessera::http
