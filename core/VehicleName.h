#pragma once
// A vehicle's name as a sensor process announces it (`--vehicle NAME`) and fusion
// publishes its map windows under (rt/NAME/map, rt/NAME/map_updates): a ROS 2 name
// token, so that the topics are valid ROS 2 names in every namespace.
//
// It travels in the USER_DATA QoS of the sensor's tessera/sensor_model writer as
// kVehicleUserDataPrefix followed by the name, never in the samples: the wire type
// stays the one older peers and other implementations read. Header-only: the sensor
// side writes it, fusion's discovery reads it, the CLI checks it.
#include <cstddef>
#include <string>
#include <string_view>

namespace tessera {

inline constexpr size_t kMaxVehicleNameChars = 63;
inline constexpr std::string_view kVehicleUserDataPrefix = "tessera.vehicle=";

// Why `name` is not a vehicle name ("" when it is): [A-Za-z][A-Za-z0-9_]*, at most
// kMaxVehicleNameChars characters.
inline std::string VehicleNameError(std::string_view name) {
  if (name.empty() || name.size() > kMaxVehicleNameChars)
    return "must have 1.." + std::to_string(kMaxVehicleNameChars) + " characters (a ROS 2 name token)";
  const auto letter = [](char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'); };
  if (!letter(name.front())) return "must start with a letter (a ROS 2 name token)";
  for (const char c : name)
    if (!letter(c) && !(c >= '0' && c <= '9') && c != '_')
      return "must hold only letters, digits and '_' (a ROS 2 name token)";
  return "";
}

// The USER_DATA bytes of a writer of vehicle `name` (a valid name).
inline std::string VehicleUserData(std::string_view name) {
  return std::string(kVehicleUserDataPrefix) + std::string(name);
}

enum class VehicleTagKind {
  kNone,       // user data without the prefix (none, or another program's): no vehicle
  kVehicle,    // the prefix and a valid name
  kMalformed,  // the prefix and anything else
};

struct VehicleTag {
  VehicleTagKind kind = VehicleTagKind::kNone;
  std::string name;  // kVehicle only
};

inline VehicleTag ParseVehicleUserData(std::string_view user_data) {
  if (user_data.substr(0, kVehicleUserDataPrefix.size()) != kVehicleUserDataPrefix) return {};
  const std::string_view name = user_data.substr(kVehicleUserDataPrefix.size());
  if (!VehicleNameError(name).empty()) return {VehicleTagKind::kMalformed, {}};
  return {VehicleTagKind::kVehicle, std::string(name)};
}

}  // namespace tessera
