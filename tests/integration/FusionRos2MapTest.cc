// rt/map for ROS 2 tools: a plain Fast DDS subscriber of nav_msgs::msg::dds_::
// OccupancyGrid_ (no Tessera code on the reading side: the QoS a ROS 2 map user
// asks for, reliable + transient local + keep last 1) decodes the map fusion
// publishes from a simulated laser, and map_msgs OccupancyGridUpdate_ rectangles
// on rt/map_updates fit in it.
#include <gtest/gtest.h>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "Ros2OccupancyGridPubSubTypes.h"
#include "integration/IntegrationTest.h"
#include "integration/TesseraProcess.h"
#include "support/WaitUntil.h"

namespace tessera {
namespace {

namespace dds = eprosima::fastdds::dds;

// A subscriber as any DDS program would write it.
class PlainSubscriber {
 public:
  explicit PlainSubscriber(int domain) {
    participant_ = dds::DomainParticipantFactory::get_instance()->create_participant(domain, dds::PARTICIPANT_QOS_DEFAULT);
    if (participant_ == nullptr) return;
    subscriber_ = participant_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  }
  ~PlainSubscriber() {
    if (participant_ == nullptr) return;
    participant_->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  dds::DataReader* reader(const std::string& topic, dds::TypeSupport type, dds::DurabilityQosPolicyKind durability,
                          int depth) {
    type.register_type(participant_);
    dds::Topic* t = participant_->create_topic(topic, type.get_type_name(), dds::TOPIC_QOS_DEFAULT);
    if (t == nullptr) return nullptr;
    dds::DataReaderQos q = dds::DATAREADER_QOS_DEFAULT;
    q.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
    q.durability().kind = durability;
    q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = depth;
    return subscriber_->create_datareader(t, q);
  }
  bool ok() const { return subscriber_ != nullptr; }

 private:
  dds::DomainParticipant* participant_ = nullptr;
  dds::Subscriber* subscriber_ = nullptr;
};

struct MapCounts {
  size_t unknown = 0, free = 0, occupied = 0, out_of_range = 0;
};
MapCounts Count(const std::vector<int8_t>& data) {
  MapCounts c;
  for (int8_t v : data) {
    if (v == -1) ++c.unknown;
    else if (v < 0 || v > 100) ++c.out_of_range;
    else if (v < 50) ++c.free;
    else if (v > 50) ++c.occupied;
  }
  return c;
}

class FusionRos2Map : public IntegrationTest {
 protected:
  FusionRos2Map() : IntegrationTest("ros2-map") {}
};

TEST_F(FusionRos2Map, APlainSubscriberDecodesTheRollingWindowAndItsUpdates) {
  const fs::path& dir = dir_;
  const int domain = domain_id_;
  const std::string& d = domain_;
  PlainSubscriber sub(domain);
  ASSERT_TRUE(sub.ok());
  dds::DataReader* updates = sub.reader("rt/map_updates", dds::TypeSupport(new map_msgs::msg::dds_::OccupancyGridUpdate_PubSubType()),
                                        dds::VOLATILE_DURABILITY_QOS, 64);
  ASSERT_NE(updates, nullptr);
  TesseraProcess fusion("fusion", {"fusion", "--domain", d, "--map-hz", "2"}, dir);
  TesseraProcess laser("laser", {"laser", "--source", "sim", "--corner", "0", "--sensor-id", "front-left", "--rate-hz",
                                 "5", "--max-scans", "20", "--domain", d},
                       dir);
  ASSERT_EQ(laser.waitExit(90.0), 0) << laser.err();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // the last map (2 Hz) and updates (4 Hz)

  // A late joiner: transient local hands it the current map at once.
  dds::DataReader* maps = sub.reader("rt/map", dds::TypeSupport(new nav_msgs::msg::dds_::OccupancyGrid_PubSubType()),
                                     dds::TRANSIENT_LOCAL_DURABILITY_QOS, 1);
  ASSERT_NE(maps, nullptr);
  nav_msgs::msg::dds_::OccupancyGrid_ map;
  bool got_map = WaitUntil(20.0, [&] {
    dds::SampleInfo info;
    bool any = false;
    while (maps->take_next_sample(&map, &info) == ReturnCode_t::RETCODE_OK) any = any || info.valid_data;
    return any;
  });
  ASSERT_TRUE(got_map) << fusion.err();

  // The defaults: 60 m x 30 m at 5 cm, world-aligned, the window's corner on whole 64-cell steps.
  EXPECT_EQ(map.info().width(), 1200u);
  EXPECT_EQ(map.info().height(), 600u);
  EXPECT_FLOAT_EQ(map.info().resolution(), 0.05f);
  ASSERT_EQ(map.data().size(), 1200u * 600u);
  const double step_m = 64 * 0.05;
  EXPECT_NEAR(std::remainder(map.info().origin().position().x(), step_m), 0.0, 1e-6);
  EXPECT_NEAR(std::remainder(map.info().origin().position().y(), step_m), 0.0, 1e-6);
  EXPECT_DOUBLE_EQ(map.info().origin().orientation().w(), 1.0);
  EXPECT_EQ(map.header().frame_id(), "map");
  // The simulated car starts at (9, 7.5) (VehiclePath::DefaultLoop) and drives 2 m/s
  // for 4 s: the window is centred on it to within a step (3.2 m) plus the drive.
  const double cx = map.info().origin().position().x() + 30.0, cy = map.info().origin().position().y() + 15.0;
  EXPECT_NEAR(cx, 9.0, 3.2 + 8.0);
  EXPECT_NEAR(cy, 7.5, 3.2 + 8.0);
  const MapCounts c = Count(map.data());
  EXPECT_EQ(c.out_of_range, 0u);
  EXPECT_GT(c.unknown, 100000u);  // one 180-degree laser sees a part of 60 x 30 m
  EXPECT_GT(c.free, 10000u);      // the car park's aisles in front of the sensor
  EXPECT_GT(c.occupied, 100u);    // cars and walls
  std::printf("rt/map %ux%u: %zu unknown, %zu free, %zu occupied\n", map.info().width(), map.info().height(), c.unknown,
              c.free, c.occupied);

  // Updates: rectangles inside the map, with as many cells as they say.
  map_msgs::msg::dds_::OccupancyGridUpdate_ u;
  dds::SampleInfo info;
  int n = 0;
  while (updates->take_next_sample(&u, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    ++n;
    EXPECT_GE(u.x(), 0);
    EXPECT_GE(u.y(), 0);
    EXPECT_LE(u.x() + static_cast<int64_t>(u.width()), 1200);
    EXPECT_LE(u.y() + static_cast<int64_t>(u.height()), 600);
    EXPECT_EQ(u.data().size(), static_cast<size_t>(u.width()) * u.height());
    EXPECT_EQ(Count(u.data()).out_of_range, 0u);
  }
  EXPECT_GT(n, 0) << "no rt/map_updates; fusion stderr:\n" << fusion.err();
  EXPECT_EQ(fusion.stop(), 0) << fusion.err();
}

}  // namespace
}  // namespace tessera
