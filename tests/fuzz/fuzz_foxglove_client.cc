// libFuzzer target for what a Foxglove client sends the gateway's /foxglove endpoint
// (gateway/foxglove/FoxgloveProtocol.h, Subscriptions::apply): text messages from any
// WebSocket client, applied in order to one client's subscriptions.
//
// Input: the messages, separated by NUL bytes. After every message: at most one
// subscription per channel (so at most four), the channels newly subscribed were not
// subscribed before it, no subscription id names two channels, every reply is a JSON
// status message of a known level, and a message refused (malformed or unsupported) is
// answered.
#include <cstdint>
#include <cstdlib>
#include <set>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "gateway/foxglove/FoxgloveProtocol.h"

namespace fg = tessera::foxglove;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > (1u << 20)) return 0;
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  fg::Subscriptions subs;
  for (size_t at = 0; at <= in.size();) {
    const size_t end = std::min(in.find('\0', at), in.size());
    const std::string_view text = in.substr(at, end - at);
    at = end + 1;
    std::set<fg::Channel> before;
    for (fg::Channel c : fg::kChannels)
      if (subs.of(c)) before.insert(c);
    const fg::Subscriptions::Outcome out = subs.apply(text);
    std::set<fg::Channel> newly;
    for (fg::Channel c : out.subscribed) {
      if (before.count(c) != 0 || !newly.insert(c).second || !subs.of(c)) std::abort();
    }
    std::set<uint32_t> ids;
    size_t held = 0;
    for (fg::Channel c : fg::kChannels) {
      if (const auto id = subs.of(c)) {
        ++held;
        if (!ids.insert(*id).second) std::abort();  // one id, one channel
      }
    }
    if (held != ids.size() || held > 4 || subs.any() != (held > 0)) std::abort();
    for (const std::string& r : out.replies) {
      const nlohmann::json j = nlohmann::json::parse(r, nullptr, /*allow_exceptions=*/false);
      if (j.is_discarded() || !j.is_object() || j.value("op", "") != "status" || !j.contains("message") ||
          !j["message"].is_string() || !j.contains("level") || !j["level"].is_number_integer())
        std::abort();
      const int level = j["level"].get<int>();
      if (level < 0 || level > 2) std::abort();
    }
    // Anything refused is answered.
    if ((out.malformed || out.unsupported) && out.replies.empty()) std::abort();
  }
  return 0;
}
