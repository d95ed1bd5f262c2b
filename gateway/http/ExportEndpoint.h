#pragma once
// /map.yaml, /map.pgm (the ROS map_server pair, gateway/MapExport.h) and /map.png
// (the same raster in the tile palette). ?level=K (decimal, 0..40) exports a
// coarser level; more than max_export_cells cells -> 413. One export runs at a time
// (memory stays bounded); X-Map-Version names the map version each was read at.
#include <mutex>
#include <optional>
#include <string_view>

#include "gateway/HttpServer.h"
#include "gateway/MapSource.h"
#include "gateway/http/RequestCounters.h"
#include "gateway/http/Response.h"

namespace tessera::http {

class ExportEndpoint {
 public:
  // All must outlive this.
  ExportEndpoint(const HttpServerOptions& options, const MapSource& source, RequestCounters& counters)
      : options_(options), source_(source), counters_(counters) {}

  static bool Serves(std::string_view path) {
    return path == "/map.yaml" || path == "/map.pgm" || path == "/map.png" || path == "/map.tar";
  }
  // `path` one that Serves().
  Response get(std::string_view path, std::string_view query);

 private:
  const HttpServerOptions& options_;
  const MapSource& source_;
  RequestCounters& counters_;
  std::mutex mu_;  // one export at a time
};

// ?level=K: nullopt when absent, -1 when malformed (not 1 or 2 decimal digits, or above 40).
std::optional<int> LevelParam(std::string_view query);
// ?reduce=mean|max (tiles and exports): absent -> kMax, walls first (MapSource.h);
// nullopt for any other value.
std::optional<BlockReduction> ReduceParam(std::string_view query);

}  // namespace tessera::http
