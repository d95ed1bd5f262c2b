#include "gateway/foxglove/FoxgloveProtocol.h"

#include <nlohmann/json.hpp>

#include "gateway/foxglove/Ros2MapSchemas.h"

namespace tessera::foxglove {

namespace {

using nlohmann::json;

const ChannelInfo kInfo[] = {
    {Channel::kMap, "/map", "cdr", "nav_msgs/msg/OccupancyGrid", "ros2msg", kOccupancyGridSchema},
    {Channel::kMapUpdates, "/map_updates", "cdr", "map_msgs/msg/OccupancyGridUpdate", "ros2msg",
     kOccupancyGridUpdateSchema},
    {Channel::kSensorStatus, "/tessera/sensor_status", "json", "tessera/SensorStatus", "jsonschema",
     kSensorStatusJsonSchema},
    {Channel::kTf, "/tf", "cdr", "tf2_msgs/msg/TFMessage", "ros2msg", kTfMessageSchema},
};

bool IsSpace(char c) { return c == ' ' || c == '\t'; }

std::string Dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

// A JSON number that is an integer in [0, 2^32): ids on the wire are uint32.
std::optional<uint32_t> U32(const json& j) {
  if (j.is_number_unsigned()) {
    const uint64_t v = j.get<uint64_t>();
    if (v <= UINT32_MAX) return static_cast<uint32_t>(v);
  } else if (j.is_number_integer()) {
    const int64_t v = j.get<int64_t>();
    if (v >= 0 && v <= int64_t{UINT32_MAX}) return static_cast<uint32_t>(v);
  }
  return std::nullopt;
}

std::optional<Channel> ChannelOf(uint32_t id) {
  for (Channel c : kChannels)
    if (static_cast<uint32_t>(c) == id) return c;
  return std::nullopt;
}

}  // namespace

const ChannelInfo& InfoOf(Channel c) { return kInfo[static_cast<uint32_t>(c) - 1]; }

bool OffersSubprotocol(std::string_view v) {
  while (!v.empty()) {
    const size_t comma = v.find(',');
    std::string_view item = v.substr(0, comma);
    while (!item.empty() && IsSpace(item.front())) item.remove_prefix(1);
    while (!item.empty() && IsSpace(item.back())) item.remove_suffix(1);
    if (item == kSubprotocol) return true;  // tokens are case-sensitive (RFC 6455 section 11.3.4)
    if (comma == std::string_view::npos) break;
    v.remove_prefix(comma + 1);
  }
  return false;
}

std::string ServerInfoJson(const std::string& name, const std::map<std::string, std::string>& metadata) {
  return Dump({{"op", "serverInfo"},
               {"name", name},
               {"capabilities", json::array()},
               {"supportedEncodings", json::array()},
               {"metadata", metadata}});
}

std::string AdvertiseJson() {
  json channels = json::array();
  for (const ChannelInfo& c : kInfo)
    channels.push_back({{"id", static_cast<uint32_t>(c.id)},
                        {"topic", c.topic},
                        {"encoding", c.encoding},
                        {"schemaName", c.schema_name},
                        {"schema", c.schema},
                        {"schemaEncoding", c.schema_encoding}});
  return Dump({{"op", "advertise"}, {"channels", std::move(channels)}});
}

std::string StatusJson(StatusLevel level, std::string_view message) {
  return Dump({{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}});
}

std::string MessageDataHead(uint32_t subscription_id, uint64_t receive_time_ns) {
  std::string h(kMessageDataHeadBytes, '\0');
  h[0] = 0x01;
  for (int i = 0; i < 4; ++i) h[1 + i] = static_cast<char>((subscription_id >> (8 * i)) & 0xff);
  for (int i = 0; i < 8; ++i) h[5 + i] = static_cast<char>((receive_time_ns >> (8 * i)) & 0xff);
  return h;
}

std::optional<uint32_t> Subscriptions::of(Channel c) const {
  for (const auto& [id, ch] : by_id_)
    if (ch == c) return id;
  return std::nullopt;
}

Subscriptions::Outcome Subscriptions::apply(std::string_view text) {
  Outcome out;
  auto fail = [&](const std::string& why) {
    out.malformed = true;
    out.replies.push_back(StatusJson(StatusLevel::kError, why));
    return out;
  };
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return fail("malformed message: expected a JSON object");
  const auto op_it = j.find("op");
  if (op_it == j.end() || !op_it->is_string()) return fail("malformed message: no string \"op\"");
  const std::string op = op_it->get<std::string>();
  if (op == "subscribe") {
    const auto subs = j.find("subscriptions");
    if (subs == j.end() || !subs->is_array()) return fail("malformed subscribe: \"subscriptions\" must be an array");
    for (const json& s : *subs) {
      const std::optional<uint32_t> id = s.is_object() && s.contains("id") ? U32(s["id"]) : std::nullopt;
      const std::optional<uint32_t> ch = s.is_object() && s.contains("channelId") ? U32(s["channelId"]) : std::nullopt;
      if (!id || !ch) {
        out.malformed = true;
        out.replies.push_back(StatusJson(StatusLevel::kError, "malformed subscription: expected {id, channelId}"));
        continue;
      }
      const uint32_t sub_id = *id, channel_id = *ch;
      const std::optional<Channel> c = ChannelOf(channel_id);
      std::string refusal;
      if (!c) {
        refusal = "channel " + std::to_string(channel_id) + " is not advertised";
      } else if (by_id_.count(sub_id) != 0) {
        refusal = "subscription id " + std::to_string(sub_id) + " is already in use";
      } else if (of(*c)) {
        refusal = "channel " + std::to_string(channel_id) + " is already subscribed";
      }
      if (!refusal.empty()) {
        out.replies.push_back(
            StatusJson(StatusLevel::kError, "subscription " + std::to_string(sub_id) + " refused: " + refusal));
        continue;
      }
      by_id_.emplace(sub_id, *c);
      out.subscribed.push_back(*c);
    }
    return out;
  }
  if (op == "unsubscribe") {
    const auto ids = j.find("subscriptionIds");
    if (ids == j.end() || !ids->is_array()) return fail("malformed unsubscribe: \"subscriptionIds\" must be an array");
    for (const json& v : *ids) {
      const std::optional<uint32_t> id = U32(v);
      if (!id) {
        out.malformed = true;
        out.replies.push_back(StatusJson(StatusLevel::kError, "malformed unsubscribe: ids are integers"));
      } else if (by_id_.erase(*id) == 0) {
        out.replies.push_back(
            StatusJson(StatusLevel::kWarning, "unsubscribe: no subscription " + std::to_string(*id)));
      }
    }
    return out;
  }
  out.unsupported = true;
  // The op as sent, but bounded: a status message is not an echo service.
  const std::string shown = op.size() > 64 ? op.substr(0, 64) + "..." : op;
  out.replies.push_back(StatusJson(StatusLevel::kWarning, "op \"" + shown + "\" is not supported by this server "
                                                          "(no capabilities); ignored"));
  return out;
}

}  // namespace tessera::foxglove
