#include "gateway/http/MetricsEndpoint.h"

#include <algorithm>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/Clock.h"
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

// Per-sensor series from fusion's counters of each sensor (the status's sensors[],
// gateway/MapFeed.cc), labelled by sensor id: a family is written only when some
// sensor has its key, so a status without fusion's adds none.
void SensorFusionSeries(PrometheusText& m, const nlohmann::json& st, int64_t now_unix_ns) {
  if (!st.is_object()) return;
  const auto sensors = st.find("sensors");
  if (sensors == st.end() || !sensors->is_array()) return;
  // Each sensor with a string id, and a value for it (nullopt: no sample).
  const auto family = [&](const char* name, const char* type, const char* help, const auto& value_of) {
    bool any = false;
    for (const nlohmann::json& s : *sensors) {
      if (!s.is_object()) continue;
      const auto id = s.find("sensor_id");
      if (id == s.end() || !id->is_string()) continue;
      const std::optional<double> v = value_of(s);
      if (!v) continue;
      if (!any) m.family(name, type, help);
      any = true;
      m.sample(name, *v, {{"sensor", id->get<std::string>()}});
    }
  };
  const auto number = [](const char* key) {
    return [key](const nlohmann::json& s) -> std::optional<double> {
      const auto v = s.find(key);
      if (v == s.end() || !v->is_number()) return std::nullopt;
      return v->get<double>();
    };
  };
  family("tessera_sensor_stale", "gauge", "1 while fusion holds the sensor stale (liveliness lost, unregistered or silent).",
         [](const nlohmann::json& s) -> std::optional<double> {
           const auto v = s.find("stale");
           if (v == s.end() || !v->is_boolean()) return std::nullopt;
           return v->get<bool>() ? 1.0 : 0.0;
         });
  family("tessera_sensor_samples_received_total", "counter", "Models fusion received from the sensor.",
         number("samples_received"));
  family("tessera_sensor_samples_fused_total", "counter", "The sensor's models fused into the grid.",
         number("samples_fused"));
  family("tessera_sensor_samples_dropped_total", "counter",
         "The sensor's models dropped by its newest-wins queue in fusion.", number("samples_dropped"));
  family("tessera_sensor_queue_depth", "gauge", "The sensor's models waiting in fusion's queue.",
         number("queue_depth"));
  // The age as /api/status shows it, else from the arrival stamp; none before a sample.
  family("tessera_sensor_last_sample_age_seconds", "gauge", "Seconds since fusion received the sensor's last model.",
         [now_unix_ns](const nlohmann::json& s) -> std::optional<double> {
           if (const auto age = s.find("last_sample_age_s"); age != s.end() && age->is_number())
             return age->get<double>();
           const auto ns = s.find("last_sample_ns");
           if (ns == s.end() || !ns->is_number_integer() || ns->get<int64_t>() <= 0) return std::nullopt;
           return std::max(0.0, static_cast<double>(now_unix_ns - ns->get<int64_t>()) * 1e-9);
         });
  const char* rejected = "tessera_sensor_samples_rejected_total";
  bool any = false;
  for (const nlohmann::json& s : *sensors) {
    if (!s.is_object()) continue;
    const auto id = s.find("sensor_id"), by = s.find("rejected_by_reason");
    if (id == s.end() || !id->is_string() || by == s.end() || !by->is_object()) continue;
    for (const auto& [reason, v] : by->items()) {
      if (!v.is_number()) continue;
      if (!any)
        m.family(rejected, "counter",
                 "The sensor's models fusion rejected, by reason (undecodable, invalid, out_of_order, other).");
      any = true;
      m.sample(rejected, v.get<double>(), {{"sensor", id->get<std::string>()}, {"reason", reason}});
    }
  }
}

// Fusion's totals beside the per-sensor series: its queue depth and its latency and
// warp histograms (ms in the status, seconds here as Prometheus wants).
void FusionSeries(PrometheusText& m, const nlohmann::json& st) {
  if (!st.is_object()) return;
  if (const auto q = st.find("queue_depth"); q != st.end() && q->is_number()) {
    m.family("tessera_fusion_queue_depth", "gauge", "Models waiting in fusion's queues, all sensors.");
    m.sample("tessera_fusion_queue_depth", q->get<double>());
  }
  const auto histogram = [&](const char* key, const std::string& name, const std::string& help) {
    const auto h = st.find(key);
    if (h == st.end() || !h->is_object()) return;
    const auto bounds = h->find("bounds_ms"), buckets = h->find("buckets"), sum = h->find("sum_ms"),
               count = h->find("count");
    if (bounds == h->end() || !bounds->is_array() || buckets == h->end() || !buckets->is_array() ||
        sum == h->end() || !sum->is_number() || count == h->end() || !count->is_number_integer() ||
        count->get<int64_t>() < 0)
      return;
    std::vector<double> bounds_s;
    std::vector<uint64_t> cumulative;
    for (const nlohmann::json& b : *bounds) {
      if (!b.is_number()) return;
      bounds_s.push_back(b.get<double>() * 1e-3);
    }
    for (const nlohmann::json& c : *buckets) {
      if (!c.is_number_integer() || c.get<int64_t>() < 0) return;
      cumulative.push_back(c.get<uint64_t>());
    }
    if (cumulative.size() != bounds_s.size() + 1) return;
    m.family(name, "histogram", help);
    m.histogram(name, bounds_s, cumulative, sum->get<double>() * 1e-3, count->get<uint64_t>());
  };
  histogram("latency_histogram_ms", "tessera_fusion_latency_seconds",
            "Fusion's latency from a sensor's stamp to its model in the grid, since fusion started.");
  histogram("warp_histogram_ms", "tessera_fusion_warp_seconds", "Fusion's warp time per model, since fusion started.");
}

void Counter(PrometheusText& m, const std::string& name, const std::string& type, const std::string& help,
             double value) {
  m.family(name, type, help);
  m.sample(name, value);
}

// The world map's tree (gateway/WorldMap.h's status: map.bytes_used, map.nodes,
// map.compactions, map.compaction_ms_total); a source whose status has no such
// numbers adds none.
void MapTreeSeries(PrometheusText& m, const nlohmann::json& st) {
  if (!st.is_object()) return;
  const auto map = st.find("map");
  if (map == st.end() || !map->is_object()) return;
  const auto series = [&](const char* key, const char* name, const char* type, const char* help, double scale) {
    const auto v = map->find(key);
    if (v != map->end() && v->is_number()) Counter(m, name, type, help, v->get<double>() * scale);
  };
  series("bytes_used", "tessera_map_wavelet_bytes", "gauge",
         "Heap bytes the world map's wavelet tree holds (its node pools with the slack left since the last "
         "compaction).",
         1.0);
  series("nodes", "tessera_map_wavelet_nodes", "gauge", "Nodes of the world map's wavelet tree, root included.", 1.0);
  series("compactions", "tessera_map_wavelet_compactions_total", "counter",
         "Times the gateway repacked the world map's wavelet tree.", 1.0);
  series("compaction_ms_total", "tessera_map_wavelet_compaction_seconds_total", "counter",
         "Time spent repacking the world map's wavelet tree (under the map's write lock).", 1e-3);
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
  const nlohmann::json status = source_.status();
  MapTreeSeries(m, status);
  m.family("tessera_http_request_duration_seconds", "histogram", "Time to answer a request (routed ones).");
  m.histogram("tessera_http_request_duration_seconds", counters_.latency.snapshot());
  for (const auto& [k, v] : SourceSamples(status)) {
    const std::string name = "tessera_" + k + "_total";
    Counter(m, name, "counter", "The map source's " + k + " (from its status).", v);
  }
  SensorSourceSeries(m, status);
  SensorFusionSeries(m, status, WallClockNs());
  FusionSeries(m, status);
  Response r;
  r.content_type = "text/plain; version=0.0.4; charset=utf-8";
  r.body = m.text();
  return r;
}

}  // namespace tessera::http
