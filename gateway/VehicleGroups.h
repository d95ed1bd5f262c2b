#pragma once
// Which sensors ride on one vehicle, for the gateway's /api/status "vehicles" and
// the viewer's markers (docs/gateway.md). Sensors send no vehicle id
// (idl/SensorModel.idl): each sample carries its T_world_vehicle only. Sensors whose
// last vehicle poses lie within a tolerance of each other are taken as one vehicle:
// two vehicles are never that close (they would collide), while one vehicle's
// sensors, sampled a scan period apart, differ by what it moved in that time.
// Pure: no clock, no I/O.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/Expected.h"
#include "core/Pose2.h"

namespace tessera {

struct VehicleGroupingOptions {
  // Two sensors are on one vehicle when their vehicle poses are within both.
  double same_vehicle_m = 1.0;
  double same_vehicle_rad = 0.5;
  Status validate() const;
};

struct SensorVehiclePose {
  std::string sensor_id;
  int64_t last_received_ns = 0;  // when its last fused sample arrived (the newest wins)
  Pose2 T_world_vehicle;
};

struct VehicleGroup {
  std::string vehicle_id;               // the smallest sensor id of the group
  std::vector<size_t> sensors;          // indices into the input, in sensor id order
  Pose2 T_world_vehicle;                // the newest of its sensors'
  int64_t last_received_ns = 0;         // that sensor's
};

// Single linkage: a sensor joins every group one of whose sensors is within the
// tolerance (joining those groups). Groups come in vehicle id order; the result
// depends on the sensors, not on their order in the input.
std::vector<VehicleGroup> GroupSensorsIntoVehicles(const std::vector<SensorVehiclePose>& sensors,
                                                   const VehicleGroupingOptions& options);

}  // namespace tessera
