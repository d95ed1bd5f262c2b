#pragma once
// What the HTTP server reads the map through, so it depends on no particular map
// owner (the fusion feed, a loaded file, a test fake).
#include <functional>
#include <nlohmann/json.hpp>

#include "core/WorldGrid.h"

namespace tessera {

class MapSource {
 public:
  virtual ~MapSource() = default;
  // Runs f while the grid cannot change (the implementation holds its lock for
  // f's duration). Called from the server's worker threads, possibly concurrently.
  virtual void withGrid(const std::function<void(const WorldGrid&)>& f) const = 0;
  // Extra status fields (sensors seen, samples fused, ...), merged into /api/status:
  // a JSON object whose top-level keys join the gateway's. Must be thread-safe.
  virtual nlohmann::json status() const = 0;
};

}  // namespace tessera
