// Map windows per vehicle, end to end: two `tessera laser --source sim --vehicle a|b`
// and one `tessera fusion`, no gateway. Fusion learns each sensor's vehicle from its
// writer's USER_DATA (the tessera/sensor_model type unchanged) and publishes
// rt/a/map, rt/b/map (transient local, read here by late joiners) and their
// rt/<vehicle>/map_updates beside rt/map (a second sensor of car a, started once the
// test's reader matched, brings the updates it counts). Both simulated cars drive the same car-park
// loop; b's clock starts 11 s earlier (--epoch-ns), so b is about 22 m further along it
// (more when its start is slow: the car's place is a function of the wall clock), and
// each window must be centred on its own car, where fusion's tessera/sensor_status says
// that car's sensor last was.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <thread>

#include "Ros2OccupancyGridPubSubTypes.h"
#include "StatusPubSubTypes.h"
#include "dds/DdsContext.h"
#include "dds/OccupancyGridCodec.h"
#include "integration/IntegrationTest.h"
#include "integration/TesseraProcess.h"
#include "support/WaitUntil.h"

namespace tessera {
namespace {

class FusionVehicleMaps : public IntegrationTest {
 protected:
  FusionVehicleMaps() : IntegrationTest("vehicle-maps") {}
};

// The newest map on `reader`, if one arrives within timeout_s.
bool TakeNewestMap(dds::DataReader* reader, nav_msgs::msg::dds_::OccupancyGrid_& map, double timeout_s) {
  return WaitUntil(timeout_s, [&] {
    nav_msgs::msg::dds_::OccupancyGrid_ m;
    dds::SampleInfo info;
    bool any = false;
    while (TakeNext(reader, m, info) == TakeResult::kSample) {
      map = m;
      any = true;
    }
    if (!any) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return any;
  });
}

size_t Observed(const nav_msgs::msg::dds_::OccupancyGrid_& map) {
  size_t n = 0;
  for (const int8_t v : map.data()) n += v >= 0 ? 1 : 0;
  return n;
}

TEST_F(FusionVehicleMaps, EachVehicleGetsItsOwnMapWindowBesideRtMap) {
  const std::string& d = domain_;
  DdsOptions o;
  o.domain_id = domain_id_;
  o.participant_name = "vehicle-maps-test";
  auto ctx = DdsContext::Create(o);
  ASSERT_TRUE(ctx.ok()) << ctx.error().ToString();
  // Volatile: made before fusion, so that it hears a's updates from the start.
  auto a_updates = (*ctx)->createReaderOn(TopicKind::kRos2MapUpdates, "rt/a/map_updates",
                                          dds::TypeSupport(new map_msgs::msg::dds_::OccupancyGridUpdate_PubSubType()));
  ASSERT_TRUE(a_updates.ok());

  TesseraProcess fusion("fusion", {"fusion", "--domain", d, "--map-hz", "2"}, dir_);
  const int64_t now_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  TesseraProcess laser_a("laser-a", {"laser", "--source", "sim", "--corner", "0", "--sensor-id", "a-front", "--vehicle",
                                     "a", "--rate-hz", "5", "--max-scans", "10", "--domain", d},
                         dir_);
  TesseraProcess laser_b("laser-b", {"laser", "--source", "sim", "--corner", "3", "--sensor-id", "b-front", "--vehicle",
                                     "b", "--rate-hz", "5", "--max-scans", "10", "--epoch-ns",
                                     std::to_string(now_ns - 11'000'000'000), "--domain", d},
                         dir_);
  ASSERT_EQ(laser_a.waitExit(90.0), 0) << laser_a.err();
  ASSERT_EQ(laser_b.waitExit(90.0), 0) << laser_b.err();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // the last maps (2 Hz) and updates (4 Hz)

  // Late joiners: transient local hands each the vehicle's current map.
  nav_msgs::msg::dds_::OccupancyGrid_ map_a, map_b, map_any;
  for (auto [topic, map] : {std::pair{"rt/a/map", &map_a}, std::pair{"rt/b/map", &map_b}, std::pair{"rt/map", &map_any}}) {
    auto reader = (*ctx)->createReaderOn(TopicKind::kRos2Map, topic,
                                         dds::TypeSupport(new nav_msgs::msg::dds_::OccupancyGrid_PubSubType()));
    ASSERT_TRUE(reader.ok()) << topic;
    ASSERT_TRUE(TakeNewestMap(*reader, *map, 20.0)) << "no " << topic << "; fusion stderr:\n" << fusion.err();
    EXPECT_TRUE(ValidateOccupancyGrid(*map).ok()) << topic;
    // rt/map's geometry and frame.
    EXPECT_EQ(map->info().width(), 1200u) << topic;
    EXPECT_EQ(map->info().height(), 600u) << topic;
    EXPECT_EQ(map->header().frame_id(), "map") << topic;
    EXPECT_GT(Observed(*map), 10000u) << topic;  // the aisles in front of the sensor
  }
  // Where each car's sensor was at its last fused sample (transient local: the last
  // status of each sensor).
  std::map<std::string, msg::SensorStat> last;
  auto status = (*ctx)->createReader(TopicKind::kSensorStatus, dds::TypeSupport(new msg::SensorStatusPubSubType()));
  ASSERT_TRUE(status.ok());
  ASSERT_TRUE(WaitUntil(20.0, [&] {
    msg::SensorStatus st;
    dds::SampleInfo info;
    while (TakeNext(*status, st, info) == TakeResult::kSample) last[st.sensor_id().to_string()] = st.stat();
    return last.count("a-front") && last.count("b-front") && last["a-front"].pose_known() &&
           last["b-front"].pose_known() && last["a-front"].samples_fused() == 10 && last["b-front"].samples_fused() == 10;
  })) << "no final sensor status of both sensors; fusion stderr:\n" << fusion.err();
  const msg::Pose2D car_a = last["a-front"].T_world_vehicle(), car_b = last["b-front"].T_world_vehicle();
  const auto centre_x = [](const nav_msgs::msg::dds_::OccupancyGrid_& m) {
    return m.info().origin().position().x() + 30.0;
  };
  const auto centre_y = [](const nav_msgs::msg::dds_::OccupancyGrid_& m) {
    return m.info().origin().position().y() + 15.0;
  };
  std::printf("rt/a/map centre (%.1f, %.1f), car a (%.1f, %.1f); rt/b/map centre (%.1f, %.1f), car b (%.1f, %.1f); "
              "rt/map centre (%.1f, %.1f)\n",
              centre_x(map_a), centre_y(map_a), car_a.x_m(), car_a.y_m(), centre_x(map_b), centre_y(map_b), car_b.x_m(),
              car_b.y_m(), centre_x(map_any), centre_y(map_any));
  // The cars must be far enough apart for the windows to tell them apart: more than two
  // window steps (3.2 m each).
  ASSERT_GT(std::hypot(car_a.x_m() - car_b.x_m(), car_a.y_m() - car_b.y_m()), 2 * 3.2 + 1.0);
  // A window moves by whole steps of 64 cells (3.2 m) once its car is more than a step
  // from its centre, so it is centred on its car's last pose to within a step per axis
  // (plus a cell of rounding).
  constexpr double kStepM = 3.2 + 0.05;
  EXPECT_NEAR(centre_x(map_a), car_a.x_m(), kStepM);
  EXPECT_NEAR(centre_y(map_a), car_a.y_m(), kStepM);
  EXPECT_NEAR(centre_x(map_b), car_b.x_m(), kStepM);
  EXPECT_NEAR(centre_y(map_b), car_b.y_m(), kStepM);
  // rt/map follows the newest pose of any sensor: one of the two cars.
  const auto near = [&](const msg::Pose2D& car) {
    return std::abs(centre_x(map_any) - car.x_m()) <= kStepM && std::abs(centre_y(map_any) - car.y_m()) <= kStepM;
  };
  EXPECT_TRUE(near(car_a) || near(car_b));

  // rt/a/map_updates is volatile and its writer is made at a's first sample: what
  // fusion wrote before this reader matched it is not delivered, and on a loaded
  // machine all of a's ten scans can come before the match. So, once matched, a second
  // sensor of car a drives on: its models must bring updates.
  ASSERT_TRUE(WaitUntil(20.0, [&] {
    dds::SubscriptionMatchedStatus st;
    (*a_updates)->get_subscription_matched_status(st);
    if (st.current_count >= 1) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return false;
  })) << "rt/a/map_updates never matched; fusion stderr:\n" << fusion.err();
  TesseraProcess laser_a2("laser-a2", {"laser", "--source", "sim", "--corner", "1", "--sensor-id", "a-rear",
                                       "--vehicle", "a", "--rate-hz", "5", "--max-scans", "10", "--domain", d},
                          dir_);
  ASSERT_EQ(laser_a2.waitExit(90.0), 0) << laser_a2.err();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // the last updates (4 Hz)
  int updates = 0;
  map_msgs::msg::dds_::OccupancyGridUpdate_ u;
  dds::SampleInfo info;
  while (TakeNext(*a_updates, u, info) == TakeResult::kSample) {
    ++updates;
    EXPECT_LE(u.x() + static_cast<int64_t>(u.width()), 1200);
    EXPECT_LE(u.y() + static_cast<int64_t>(u.height()), 600);
    EXPECT_EQ(u.data().size(), static_cast<size_t>(u.width()) * u.height());
  }
  EXPECT_GT(updates, 0) << "no rt/a/map_updates; fusion stderr:\n" << fusion.err();
  EXPECT_EQ(fusion.stop(), 0) << fusion.err();
}

}  // namespace
}  // namespace tessera
