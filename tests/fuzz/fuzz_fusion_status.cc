// libFuzzer target for tessera/fusion_status as the gateway takes it off the wire: CDR
// deserialization of msg::FusionStatus (idl/Status.idl), MapFeed::onFusionStatus and
// publishStatus into the map's status, then what clients read of it: /api/status's
// JSON and /ws's "poses" (http::PosesMessage). Any publisher on the domain can write
// this topic, so every field is untrusted: ids of any bytes, NaN poses, shard numbers
// out of range, a thousand sensors.
//
// Beyond "no crash, no sanitizer report": both texts are JSON that parses back (bytes
// that are not UTF-8 written as U+FFFD), the status lists at most the fusions the
// feed keeps, and the poses message names only sensors of the status.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "StatusPubSubTypes.h"
#include "gateway/MapFeed.h"
#include "gateway/WorldMap.h"
#include "gateway/http/WebSocketFeed.h"
#include "tests/fuzz/FuzzCdr.h"

namespace {
std::string Text(const nlohmann::json& j) { return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace); }
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  tessera::msg::FusionStatus m;
  if (!tessera::fuzz::FromCdr<tessera::msg::FusionStatusPubSubType>(data, size, m)) return 0;
  tessera::WorldMap map(tessera::WorldMapOptions{});
  tessera::MapFeed feed(map, tessera::MapFeedOptions{});
  const int64_t t0 = 1'000'000'000;
  feed.onFusionStatus(m, t0);
  // The same fusion again, a second later, and one under another id: the kept set.
  feed.onFusionStatus(m, t0 + 1'000'000'000);
  tessera::msg::FusionStatus other = m;
  other.fusion_id(std::string("other"));
  feed.onFusionStatus(other, t0 + 1'500'000'000);
  feed.publishStatus(t0 + 2'000'000'000);
  const nlohmann::json status = map.status();
  const nlohmann::json back = nlohmann::json::parse(Text(status), nullptr, /*allow_exceptions=*/false);
  if (back.is_discarded() || !back.is_object()) std::abort();
  const auto shards = status.find("fusion_shards");
  if (shards == status.end() || !shards->is_array() || shards->size() > tessera::MapFeed::kMaxFusions) std::abort();
  const nlohmann::json poses = tessera::http::PosesMessage(status);
  if (!poses.is_null()) {
    const nlohmann::json pback = nlohmann::json::parse(Text(poses), nullptr, /*allow_exceptions=*/false);
    if (pback.is_discarded() || pback.value("type", "") != "poses") std::abort();
    std::set<std::string> ids;
    for (const auto& s : status.value("sensors", nlohmann::json::array())) ids.insert(s.value("sensor_id", ""));
    for (const auto& s : poses.at("sensors"))
      if (ids.count(s.value("sensor_id", "")) == 0) std::abort();
  }
  return 0;
}
