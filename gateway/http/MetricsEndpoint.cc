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
  Counter(m, "tessera_map_version", "gauge", "The map source's version.", static_cast<double>(source_.version()));
  m.family("tessera_http_request_duration_seconds", "histogram", "Time to answer a request (routed ones).");
  m.histogram("tessera_http_request_duration_seconds", counters_.latency.snapshot());
  for (const auto& [k, v] : SourceSamples(source_.status())) {
    const std::string name = "tessera_" + k + "_total";
    Counter(m, name, "counter", "The map source's " + k + " (from its status).", v);
  }
  Response r;
  r.content_type = "text/plain; version=0.0.4; charset=utf-8";
  r.body = m.text();
  return r;
}

}  // namespace tessera::http
