// The Foxglove protocol's messages and one client's subscriptions
// (gateway/foxglove/FoxgloveProtocol.h).
#include <gtest/gtest.h>

#include <string>

#include <nlohmann/json.hpp>

#include "gateway/foxglove/FoxgloveProtocol.h"

namespace tessera::foxglove {
namespace {

using nlohmann::json;

TEST(FoxgloveProtocol, SubprotocolOffers) {
  EXPECT_TRUE(OffersSubprotocol("foxglove.websocket.v1"));
  EXPECT_TRUE(OffersSubprotocol("x, foxglove.websocket.v1"));
  EXPECT_TRUE(OffersSubprotocol(" foxglove.websocket.v1 ,y"));
  EXPECT_FALSE(OffersSubprotocol(""));
  EXPECT_FALSE(OffersSubprotocol("foxglove.websocket.v10"));
  EXPECT_FALSE(OffersSubprotocol("Foxglove.websocket.v1"));
  EXPECT_FALSE(OffersSubprotocol("foxglove.websocket.v1x, foxglove"));
}

TEST(FoxgloveProtocol, ServerInfoAndAdvertise) {
  const json info = json::parse(ServerInfoJson("tessera gateway", {{"k", "v"}}));
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["capabilities"], json::array());
  EXPECT_EQ(info["metadata"]["k"], "v");
  const json adv = json::parse(AdvertiseJson());
  EXPECT_EQ(adv["op"], "advertise");
  ASSERT_EQ(adv["channels"].size(), 4u);
  const json& map = adv["channels"][0];
  EXPECT_EQ(map["id"], 1);
  EXPECT_EQ(map["topic"], "/map");
  EXPECT_EQ(map["encoding"], "cdr");
  EXPECT_EQ(map["schemaName"], "nav_msgs/msg/OccupancyGrid");
  EXPECT_EQ(map["schemaEncoding"], "ros2msg");
  const std::string schema = map["schema"];
  for (const char* dep : {"MSG: std_msgs/Header\n", "MSG: builtin_interfaces/Time\n", "MSG: nav_msgs/MapMetaData\n",
                          "MSG: geometry_msgs/Pose\n", "MSG: geometry_msgs/Point\n", "MSG: geometry_msgs/Quaternion\n"})
    EXPECT_NE(schema.find(std::string(80, '=') + "\n" + dep), std::string::npos) << dep;
  EXPECT_EQ(adv["channels"][1]["topic"], "/map_updates");
  EXPECT_EQ(adv["channels"][1]["schemaName"], "map_msgs/msg/OccupancyGridUpdate");
  EXPECT_EQ(adv["channels"][2]["topic"], "/tessera/sensor_status");
  EXPECT_EQ(adv["channels"][2]["encoding"], "json");
  EXPECT_EQ(adv["channels"][2]["schemaEncoding"], "jsonschema");
  EXPECT_TRUE(json::parse(std::string(adv["channels"][2]["schema"])).is_object());
  EXPECT_EQ(adv["channels"][3]["topic"], "/tf");
  EXPECT_EQ(adv["channels"][3]["encoding"], "cdr");
  EXPECT_EQ(adv["channels"][3]["schemaName"], "tf2_msgs/msg/TFMessage");
  const std::string tf_schema = adv["channels"][3]["schema"];
  for (const char* dep : {"MSG: geometry_msgs/TransformStamped\n", "MSG: std_msgs/Header\n", "MSG: geometry_msgs/Transform\n",
                          "MSG: geometry_msgs/Vector3\n", "MSG: geometry_msgs/Quaternion\n"})
    EXPECT_NE(tf_schema.find(std::string(80, '=') + "\n" + dep), std::string::npos) << dep;
}

TEST(FoxgloveProtocol, MessageDataHeadIsLittleEndian) {
  const std::string h = MessageDataHead(0x04030201u, 0x0c0b0a0908070605ull);
  ASSERT_EQ(h.size(), kMessageDataHeadBytes);
  EXPECT_EQ(h, std::string("\x01\x01\x02\x03\x04\x05\x06\x07\x08\x09\x0a\x0b\x0c", 13));
}

TEST(FoxgloveProtocol, SubscribeAndUnsubscribe) {
  Subscriptions s;
  auto o = s.apply(R"({"op":"subscribe","subscriptions":[{"id":7,"channelId":1},{"id":8,"channelId":2}]})");
  EXPECT_FALSE(o.malformed);
  EXPECT_TRUE(o.replies.empty());
  ASSERT_EQ(o.subscribed.size(), 2u);
  EXPECT_EQ(s.of(Channel::kMap), 7u);
  EXPECT_EQ(s.of(Channel::kMapUpdates), 8u);
  EXPECT_FALSE(s.of(Channel::kSensorStatus));
  o = s.apply(R"({"op":"unsubscribe","subscriptionIds":[7]})");
  EXPECT_TRUE(o.replies.empty());
  EXPECT_FALSE(s.of(Channel::kMap));
  o = s.apply(R"({"op":"unsubscribe","subscriptionIds":[7]})");  // gone already: a warning
  ASSERT_EQ(o.replies.size(), 1u);
  EXPECT_EQ(json::parse(o.replies[0])["level"], 1);
}

TEST(FoxgloveProtocol, SubscriptionsThatAreRefused) {
  Subscriptions s;
  ASSERT_TRUE(s.apply(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]})").replies.empty());
  for (const char* bad : {
           R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":2}]})",   // id in use
           R"({"op":"subscribe","subscriptions":[{"id":2,"channelId":1}]})",   // channel subscribed
           R"({"op":"subscribe","subscriptions":[{"id":3,"channelId":99}]})",  // not advertised
           R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":2}]})",  // not a u32
           R"({"op":"subscribe","subscriptions":[{"id":4294967296,"channelId":2}]})",
           R"({"op":"subscribe","subscriptions":[{"id":"4","channelId":2}]})",
       }) {
    const auto o = s.apply(bad);
    ASSERT_EQ(o.replies.size(), 1u) << bad;
    EXPECT_EQ(json::parse(o.replies[0])["op"], "status");
    EXPECT_EQ(json::parse(o.replies[0])["level"], 2) << bad;
    EXPECT_TRUE(o.subscribed.empty()) << bad;
  }
  EXPECT_FALSE(s.of(Channel::kMapUpdates));
}

TEST(FoxgloveProtocol, MalformedAndUnsupportedMessages) {
  Subscriptions s;
  for (const char* bad : {"", "not json", "[1,2]", "{}", R"({"op":5})", R"({"op":"subscribe"})",
                          R"({"op":"subscribe","subscriptions":{}})", R"({"op":"unsubscribe","subscriptionIds":3})",
                          "{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":1,\"channelId\":1}]"}) {
    const auto o = s.apply(bad);
    EXPECT_TRUE(o.malformed) << bad;
    ASSERT_EQ(o.replies.size(), 1u) << bad;
    EXPECT_EQ(json::parse(o.replies[0])["level"], 2) << bad;
  }
  const auto o = s.apply(R"({"op":"getParameters","parameterNames":[]})");
  EXPECT_FALSE(o.malformed);
  EXPECT_TRUE(o.unsupported);
  ASSERT_EQ(o.replies.size(), 1u);
  EXPECT_EQ(json::parse(o.replies[0])["level"], 1);
  EXPECT_FALSE(s.any());
}

TEST(FoxgloveProtocol, EveryChannelInOneSubscribe) {
  Subscriptions s;
  auto o = s.apply(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1},{"id":2,"channelId":2},)"
                   R"({"id":3,"channelId":3},{"id":4,"channelId":4}]})");
  EXPECT_EQ(o.subscribed.size(), 4u);
  EXPECT_TRUE(o.replies.empty());
}

}  // namespace
}  // namespace tessera::foxglove
