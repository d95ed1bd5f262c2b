#pragma once
// The Foxglove WebSocket protocol (foxglove.websocket.v1, the ws-protocol
// repository's docs/spec.md) as the gateway speaks it, pure: the server's JSON
// messages, the binary Message Data frame, and one client's subscriptions built
// from what it sends. The connection is gateway/http/FoxgloveSession.h's, the
// sending gateway/http/FoxgloveFeed.h's.
//
// The server advertises four channels and takes no client data (no capabilities):
//   1 /map                    cdr   nav_msgs/msg/OccupancyGrid (ros2msg)
//   2 /map_updates            cdr   map_msgs/msg/OccupancyGridUpdate (ros2msg)
//   3 /tessera/sensor_status  json  (jsonschema)
//   4 /tf                     cdr   tf2_msgs/msg/TFMessage (ros2msg): vehicles and sensors
// Of the client's messages only "subscribe" and "unsubscribe" act; any other op
// is answered with a warning status and ignored; text that is not a JSON object
// with a string "op", or a subscribe or unsubscribe of the wrong shape, with an
// error status.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace tessera::foxglove {

inline constexpr std::string_view kSubprotocol = "foxglove.websocket.v1";

enum class Channel : uint32_t { kMap = 1, kMapUpdates = 2, kSensorStatus = 3, kTf = 4 };
inline constexpr Channel kChannels[] = {Channel::kMap, Channel::kMapUpdates, Channel::kSensorStatus, Channel::kTf};

struct ChannelInfo {
  Channel id;
  std::string_view topic, encoding, schema_name, schema_encoding, schema;
};
const ChannelInfo& InfoOf(Channel c);

// Whether a Sec-WebSocket-Protocol header value (a comma-separated list; several
// headers arrive joined with commas) offers kSubprotocol.
bool OffersSubprotocol(std::string_view header_value);

// {"op":"serverInfo","name":...,"capabilities":[],"supportedEncodings":[],"metadata":{...}}
std::string ServerInfoJson(const std::string& name, const std::map<std::string, std::string>& metadata);
// {"op":"advertise","channels":[...]} with the four channels.
std::string AdvertiseJson();

enum class StatusLevel { kInfo = 0, kWarning = 1, kError = 2 };
// {"op":"status","level":L,"message":...}
std::string StatusJson(StatusLevel level, std::string_view message);

// The head of a Message Data frame: opcode 0x01, the subscription id (u32 LE), the
// receive timestamp (u64 LE, ns); the payload follows it.
inline constexpr size_t kMessageDataHeadBytes = 13;
std::string MessageDataHead(uint32_t subscription_id, uint64_t receive_time_ns);

// One client's subscriptions: at most one per channel (the spec's rule), so at
// most four whatever the client sends; ids are the client's own.
class Subscriptions {
 public:
  struct Outcome {
    std::vector<std::string> replies;  // status messages to send back, in order
    std::vector<Channel> subscribed;   // channels newly subscribed (their first message is due)
    bool malformed = false;            // not JSON, no op, or a subscribe/unsubscribe of the wrong shape
    bool unsupported = false;          // a well-formed op the server does not take
  };
  // Applies one text message from the client.
  Outcome apply(std::string_view text);

  // The client's subscription id for a channel, if it has one.
  std::optional<uint32_t> of(Channel c) const;
  bool any() const { return !by_id_.empty(); }

 private:
  std::map<uint32_t, Channel> by_id_;
};

}  // namespace tessera::foxglove
