#include "gateway/http/RequestCounters.h"

#include <algorithm>

namespace tessera::http {

void RequestCounters::count(int status) {
  size_t i = 0;
  while (i < kNumCodes && kCodes[i] != status) ++i;
  ++by_code_[i];
}

uint64_t RequestCounters::counted(int status) const {
  for (size_t i = 0; i < kNumCodes; ++i)
    if (kCodes[i] == status) return by_code_[i].load();
  return 0;
}

HttpCounters RequestCounters::snapshot() const {
  HttpCounters c;
  c.requests = requests.load();
  c.tiles_served = tiles_served.load();
  c.not_modified = counted(304);
  c.bad_requests = counted(400);
  c.unauthorized = counted(401);
  c.not_found = counted(404);
  c.method_not_allowed = counted(405);
  c.too_large = counted(413);
  c.too_many_headers = counted(431);
  c.unavailable = counted(503);
  c.internal_errors = counted(500);
  c.odd_paths = odd_paths.load();
  c.rejected_before_routing = rejected_before_routing.load();
  c.connections_open = static_cast<uint64_t>(std::max(connections_open.load(), 0));
  c.connections_refused = connections_refused.load();
  c.exports = exports.load();
  return c;
}

}  // namespace tessera::http
