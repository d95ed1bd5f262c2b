#pragma once
// The server's request counters (thread-safe): every routed request, answers by
// status code, odd paths, the rejections before routing, open and refused connections, tiles and exports served, and
// the latency histogram. /api/status, /metrics and HttpServer::counters() read them.
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

#include "gateway/HttpServer.h"
#include "gateway/Metrics.h"

namespace tessera::http {

class RequestCounters {
 public:
  // The status codes counted one by one (requests by code in /metrics); any other
  // code is counted as "other".
  static constexpr int kCodes[] = {200, 304, 400, 401, 404, 405, 413, 431, 500, 503};
  static constexpr size_t kNumCodes = sizeof kCodes / sizeof kCodes[0];

  void count(int status);
  uint64_t counted(int status) const;    // 0 for a code not in kCodes
  uint64_t countedAt(size_t i) const { return by_code_[i].load(); }  // i == kNumCodes: other codes

  // HttpCounters without the WebSocket fields (those are the feed's).
  HttpCounters snapshot() const;

  std::atomic<uint64_t> requests{0}, tiles_served{0}, odd_paths{0}, rejected_before_routing{0}, exports{0};
  std::atomic<int> connections_open{0};  // HTTP and WebSocket (http::ConnectionTicket)
  std::atomic<uint64_t> connections_refused{0};  // closed at accept: max_connections were open
  LatencyHistogram latency;

 private:
  std::array<std::atomic<uint64_t>, kNumCodes + 1> by_code_{};  // last: other codes
};

}  // namespace tessera::http
