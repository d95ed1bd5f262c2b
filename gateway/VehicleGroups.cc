#include "gateway/VehicleGroups.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace tessera {

Status VehicleGroupingOptions::validate() const {
  if (!(same_vehicle_m >= 0.0) || !std::isfinite(same_vehicle_m))
    return MakeError(ErrorKind::kInvalidArgument, "same_vehicle_m must be finite and >= 0");
  if (!(same_vehicle_rad >= 0.0) || !(same_vehicle_rad <= M_PI))
    return MakeError(ErrorKind::kInvalidArgument, "same_vehicle_rad must be in [0, pi]");
  return OkStatus();
}

namespace {

bool Near(const Pose2& a, const Pose2& b, const VehicleGroupingOptions& o) {
  const double d = std::hypot(a.x_m - b.x_m, a.y_m - b.y_m);
  const double yaw = std::abs(Pose2::NormalizeAngle(a.yaw_rad - b.yaw_rad));
  return d <= o.same_vehicle_m && yaw <= o.same_vehicle_rad;
}

size_t Root(std::vector<size_t>& parent, size_t i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

}  // namespace

std::vector<VehicleGroup> GroupSensorsIntoVehicles(const std::vector<SensorVehiclePose>& sensors,
                                                   const VehicleGroupingOptions& options) {
  const size_t n = sensors.size();
  std::vector<size_t> parent(n);
  std::iota(parent.begin(), parent.end(), size_t{0});
  // A fleet is a handful of vehicles with a few sensors each: all pairs are cheap.
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j)
      if (Near(sensors[i].T_world_vehicle, sensors[j].T_world_vehicle, options))
        parent[Root(parent, i)] = Root(parent, j);
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return sensors[a].sensor_id < sensors[b].sensor_id; });
  std::vector<VehicleGroup> groups;
  std::vector<size_t> group_of_root(n, n);
  for (size_t i : order) {
    const size_t r = Root(parent, i);
    if (group_of_root[r] == n) {
      group_of_root[r] = groups.size();
      groups.push_back({sensors[i].sensor_id, {}, sensors[i].T_world_vehicle, sensors[i].last_received_ns});
    }
    VehicleGroup& g = groups[group_of_root[r]];
    g.sensors.push_back(i);
    if (sensors[i].last_received_ns > g.last_received_ns) {
      g.last_received_ns = sensors[i].last_received_ns;
      g.T_world_vehicle = sensors[i].T_world_vehicle;
    }
  }
  return groups;  // in vehicle id order: each group's id is the first sensor id met
}

}  // namespace tessera
