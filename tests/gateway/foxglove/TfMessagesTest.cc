// The vehicles' and sensors' frames as tf2_msgs/msg/TFMessage (gateway/foxglove/
// TfMessages.h), decoded with the generated type.
#include <gtest/gtest.h>

#include <cmath>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "Ros2TfPubSubTypes.h"
#include "gateway/foxglove/TfMessages.h"

namespace tessera::foxglove {
namespace {

tf2_msgs::msg::dds_::TFMessage_ Decode(const std::string& cdr) {
  tf2_msgs::msg::dds_::TFMessage_PubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(cdr.size()));
  std::copy(cdr.begin(), cdr.end(), payload.data);
  payload.length = static_cast<uint32_t>(cdr.size());
  tf2_msgs::msg::dds_::TFMessage_ msg;
  EXPECT_TRUE(type.deserialize(&payload, &msg));
  return msg;
}

TEST(TfMessages, VehiclesHangFromTheMapAndSensorsFromTheirVehicle) {
  const nlohmann::json status = {
      {"vehicles", {{{"vehicle_id", "car"}, {"T_world_vehicle", {{"x_m", 10.0}, {"y_m", -2.0}, {"yaw_rad", M_PI / 2}}}}}},
      {"sensors",
       {{{"sensor_id", "front"}, {"vehicle_id", "car"},
         {"T_world_sensor", {{"x_m", 10.0}, {"y_m", 0.0}, {"yaw_rad", M_PI / 2}}}},   // 2 m ahead of the car
        {{"sensor_id", "loose"}, {"vehicle_id", nullptr}, {"T_world_sensor", {{"x_m", 1.0}, {"y_m", 2.0}, {"yaw_rad", 0.0}}}},
        {{"sensor_id", "unposed"}, {"vehicle_id", nullptr}, {"T_world_sensor", nullptr}}}}};
  auto cdr = TfMessageCdr(status, {12, 34}, "map");
  ASSERT_TRUE(cdr.ok()) << cdr.error().ToString();
  ASSERT_GE(cdr->size(), 4u);
  EXPECT_EQ(cdr->substr(0, 4), std::string("\x00\x01\x00\x00", 4));  // CDR little endian
  const auto msg = Decode(*cdr);
  ASSERT_EQ(msg.transforms().size(), 3u);
  const auto& car = msg.transforms()[0];
  EXPECT_EQ(car.header().frame_id(), "map");
  EXPECT_EQ(car.child_frame_id(), "vehicle/car");
  EXPECT_EQ(car.header().stamp().sec(), 12);
  EXPECT_EQ(car.header().stamp().nanosec(), 34u);
  EXPECT_DOUBLE_EQ(car.transform().translation().x(), 10.0);
  EXPECT_DOUBLE_EQ(car.transform().translation().y(), -2.0);
  EXPECT_NEAR(car.transform().rotation().z(), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(car.transform().rotation().w(), std::sqrt(0.5), 1e-15);
  const auto& front = msg.transforms()[1];
  EXPECT_EQ(front.header().frame_id(), "vehicle/car");
  EXPECT_EQ(front.child_frame_id(), "sensor/front");
  EXPECT_NEAR(front.transform().translation().x(), 2.0, 1e-12);  // along the car's x
  EXPECT_NEAR(front.transform().translation().y(), 0.0, 1e-12);
  EXPECT_NEAR(front.transform().rotation().w(), 1.0, 1e-12);
  const auto& loose = msg.transforms()[2];
  EXPECT_EQ(loose.header().frame_id(), "map");
  EXPECT_EQ(loose.child_frame_id(), "sensor/loose");
}

TEST(TfMessages, NothingPosedIsAnEmptyMessage) {
  for (const nlohmann::json& status :
       {nlohmann::json::object(), nlohmann::json(nullptr), nlohmann::json{{"vehicles", 3}, {"sensors", "x"}},
        nlohmann::json{{"vehicles", {{{"vehicle_id", "v"}, {"T_world_vehicle", {{"x_m", NAN}, {"y_m", 0}, {"yaw_rad", 0}}}}}}}}) {
    auto cdr = TfMessageCdr(status, {}, "map");
    ASSERT_TRUE(cdr.ok());
    EXPECT_TRUE(Decode(*cdr).transforms().empty()) << status.dump();
  }
}

}  // namespace
}  // namespace tessera::foxglove
