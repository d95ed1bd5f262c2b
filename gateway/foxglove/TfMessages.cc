#include "gateway/foxglove/TfMessages.h"

#include <cmath>
#include <map>
#include <optional>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "Ros2TfPubSubTypes.h"
#include "core/Pose2.h"

namespace tessera::foxglove {

namespace {

std::optional<Pose2> PoseOf(const nlohmann::json& j) {
  if (!j.is_object()) return std::nullopt;
  for (const char* k : {"x_m", "y_m", "yaw_rad"})
    if (!j.contains(k) || !j[k].is_number() || !std::isfinite(j[k].get<double>())) return std::nullopt;
  return Pose2{j["x_m"].get<double>(), j["y_m"].get<double>(), j["yaw_rad"].get<double>()};
}

std::optional<std::string> StringAt(const nlohmann::json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_string() || j[key].get<std::string>().empty()) return std::nullopt;
  return j[key].get<std::string>();
}

geometry_msgs::msg::dds_::TransformStamped_ Transform(const std::string& parent, const std::string& child,
                                                      const Pose2& T, Ros2Time stamp) {
  geometry_msgs::msg::dds_::TransformStamped_ t;
  t.header().stamp().sec(stamp.sec);
  t.header().stamp().nanosec(stamp.nanosec);
  t.header().frame_id(parent);
  t.child_frame_id(child);
  t.transform().translation().x(T.x_m);
  t.transform().translation().y(T.y_m);
  t.transform().translation().z(0.0);
  t.transform().rotation().x(0.0);
  t.transform().rotation().y(0.0);
  t.transform().rotation().z(std::sin(0.5 * T.yaw_rad));
  t.transform().rotation().w(std::cos(0.5 * T.yaw_rad));
  return t;
}

}  // namespace

Expected<std::string> TfMessageCdr(const nlohmann::json& status, Ros2Time stamp, const std::string& map_frame) {
  tf2_msgs::msg::dds_::TFMessage_ msg;
  std::map<std::string, Pose2> vehicles;
  if (status.is_object() && status.contains("vehicles") && status["vehicles"].is_array())
    for (const nlohmann::json& v : status["vehicles"]) {
      const auto id = StringAt(v, "vehicle_id");
      const auto T = PoseOf(v.is_object() && v.contains("T_world_vehicle") ? v["T_world_vehicle"] : nlohmann::json());
      if (!id || !T) continue;
      vehicles.emplace(*id, *T);
      msg.transforms().push_back(Transform(map_frame, "vehicle/" + *id, *T, stamp));
    }
  if (status.is_object() && status.contains("sensors") && status["sensors"].is_array())
    for (const nlohmann::json& s : status["sensors"]) {
      const auto id = StringAt(s, "sensor_id");
      const auto T_world_sensor = PoseOf(s.is_object() && s.contains("T_world_sensor") ? s["T_world_sensor"] : nlohmann::json());
      if (!id || !T_world_sensor) continue;
      const auto vehicle = StringAt(s, "vehicle_id");
      const auto it = vehicle ? vehicles.find(*vehicle) : vehicles.end();
      if (it == vehicles.end()) {
        msg.transforms().push_back(Transform(map_frame, "sensor/" + *id, *T_world_sensor, stamp));
      } else {
        msg.transforms().push_back(
            Transform("vehicle/" + it->first, "sensor/" + *id, it->second.inverse() * *T_world_sensor, stamp));
      }
    }
  tf2_msgs::msg::dds_::TFMessage_PubSubType type;
  const uint32_t size = type.getSerializedSizeProvider(&msg)();
  eprosima::fastrtps::rtps::SerializedPayload_t payload(size);
  if (!type.serialize(&msg, &payload))
    return MakeError(ErrorKind::kInconsistent, "CDR serialization of a " + std::to_string(size) + "-byte TFMessage failed");
  return std::string(reinterpret_cast<const char*>(payload.data), payload.length);
}

}  // namespace tessera::foxglove
