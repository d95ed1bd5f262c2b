#pragma once
// /metrics: Prometheus text format 0.0.4 (gateway/Metrics.h): requests by status
// code, the rejections before routing, connections, odd paths, tiles, exports, the tile cache, the
// WebSocket feed, the Foxglove feed, the map version, the world map's tree bytes, nodes
// and compactions (tessera_map_wavelet_*, from its status's map block), request latency, the MapSource's sample
// counters wherever in its status (top level or one object down) they are, and each
// sensor's source counters (tessera_sensor_source_*{sensor="..."}) from its status's
// sensors array.
#include "gateway/MapSource.h"
#include "gateway/TileCache.h"
#include "gateway/http/FoxgloveFeed.h"
#include "gateway/http/RequestCounters.h"
#include "gateway/http/Response.h"
#include "gateway/http/WebSocketFeed.h"

namespace tessera::http {

class MetricsEndpoint {
 public:
  // All must outlive this.
  MetricsEndpoint(const MapSource& source, const TileCache& cache, const RequestCounters& counters,
                  const WebSocketFeed& feed, const FoxgloveFeed& foxglove)
      : source_(source), cache_(cache), counters_(counters), feed_(feed), foxglove_(foxglove) {}

  Response get() const;

 private:
  const MapSource& source_;
  const TileCache& cache_;
  const RequestCounters& counters_;
  const WebSocketFeed& feed_;
  const FoxgloveFeed& foxglove_;
};

}  // namespace tessera::http
