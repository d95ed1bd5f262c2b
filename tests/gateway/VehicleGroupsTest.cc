// Sensors grouped into vehicles by their vehicle poses (gateway/VehicleGroups.h).
#include "gateway/VehicleGroups.h"

#include <gtest/gtest.h>

#include <cmath>

namespace tessera {
namespace {

TEST(VehicleGroups, SensorsOfOneCarAScanApartAreOneVehicle) {
  // The demo's car: four lasers, their last samples up to a scan apart (0.3 m at
  // 3 m/s and 10 Hz); a second vehicle 20 m away.
  const std::vector<SensorVehiclePose> s = {{"sick-rear-left", 300, {10.3, 0.0, 0.02}},
                                            {"sick-front-left", 100, {10.0, 0.0, 0.0}},
                                            {"other", 500, {30.0, 0.0, 0.0}},
                                            {"sick-front-right", 200, {10.1, 0.0, 0.01}}};
  const auto g = GroupSensorsIntoVehicles(s, {});
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g[0].vehicle_id, "other");
  EXPECT_EQ(g[0].sensors, (std::vector<size_t>{2}));
  EXPECT_EQ(g[1].vehicle_id, "sick-front-left");
  EXPECT_EQ(g[1].sensors, (std::vector<size_t>{1, 3, 0}));  // in sensor id order
  EXPECT_DOUBLE_EQ(g[1].T_world_vehicle.x_m, 10.3);      // the newest sample's
  EXPECT_EQ(g[1].last_received_ns, 300);
}

TEST(VehicleGroups, TheSamePlaceFacingElsewhereIsAnotherVehicle) {
  const auto g = GroupSensorsIntoVehicles({{"a", 1, {0.0, 0.0, 0.0}}, {"b", 1, {0.2, 0.0, 2.0}}}, {});
  EXPECT_EQ(g.size(), 2u);
}

TEST(VehicleGroups, HeadingsAcrossPiAreNear) {
  const auto g = GroupSensorsIntoVehicles({{"a", 1, {0.0, 0.0, M_PI - 0.05}}, {"b", 1, {0.0, 0.0, -M_PI + 0.05}}}, {});
  EXPECT_EQ(g.size(), 1u);
}

TEST(VehicleGroups, ALinkJoinsTwoGroups) {
  // a and c are 1.6 m apart, each within 0.8 m of b: one vehicle (single linkage),
  // whatever the input order.
  const std::vector<SensorVehiclePose> s = {{"c", 1, {1.6, 0.0, 0.0}}, {"a", 2, {0.0, 0.0, 0.0}}, {"b", 3, {0.8, 0.0, 0.0}}};
  const auto g = GroupSensorsIntoVehicles(s, {});
  ASSERT_EQ(g.size(), 1u);
  EXPECT_EQ(g[0].vehicle_id, "a");
  EXPECT_EQ(g[0].sensors, (std::vector<size_t>{1, 2, 0}));
}

TEST(VehicleGroups, ZeroToleranceKeysVehiclesBySensor) {
  VehicleGroupingOptions o;
  o.same_vehicle_m = 0.0;
  o.same_vehicle_rad = 0.0;
  ASSERT_TRUE(o.validate().ok());
  const auto g = GroupSensorsIntoVehicles({{"a", 1, {0.0, 0.0, 0.0}}, {"b", 1, {0.01, 0.0, 0.0}}}, o);
  EXPECT_EQ(g.size(), 2u);
  EXPECT_TRUE(GroupSensorsIntoVehicles({}, o).empty());
}

TEST(VehicleGroups, OptionsAreChecked) {
  VehicleGroupingOptions o;
  o.same_vehicle_m = -1.0;
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.same_vehicle_rad = 4.0;
  EXPECT_FALSE(o.validate().ok());
}

}  // namespace
}  // namespace tessera
