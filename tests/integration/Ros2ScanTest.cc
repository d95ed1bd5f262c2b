// A ROS 2-typed LaserScan published by a plain Fast DDS writer on rt/scan (as a
// ROS 2 node's /scan appears on the wire) is picked up by `tessera laser --source
// ros2`, modelled, and fused: fusion's status counts it and names the sensor.
#include <gtest/gtest.h>

#include <cmath>

#include "Ros2LaserScanPubSubTypes.h"
#include "StatusPubSubTypes.h"
#include "dds/DdsContext.h"
#include "integration/IntegrationTest.h"
#include "integration/TesseraProcess.h"

namespace tessera {
namespace {

class Ros2Scan : public IntegrationTest {
 protected:
  Ros2Scan() : IntegrationTest("ros2") {}
};

TEST_F(Ros2Scan, LaserScanOnRtScanEndsUpInTheMap) {
  const fs::path& dir = dir_;
  const int domain = domain_id_;
  const std::string& d = domain_;
  TesseraProcess fusion("fusion", {"fusion", "--domain", d}, dir);
  TesseraProcess laser("laser", {"laser", "--source", "ros2", "--sensor-id", "ros-front", "--domain", d, "--max-scans",
                                 "3", "--pose", "1.0", "2.0", "0.5"},
                       dir);

  DdsOptions o;
  o.domain_id = domain;
  auto ctx = DdsContext::Create(o);
  ASSERT_TRUE(ctx.ok());
  auto writer = (*ctx)->createWriter(TopicKind::kRos2Scan,
                                     dds::TypeSupport(new sensor_msgs::msg::dds_::LaserScan_PubSubType()));
  auto status = (*ctx)->createReader(TopicKind::kFusionStatus, dds::TypeSupport(new msg::FusionStatusPubSubType()));
  ASSERT_TRUE(writer.ok() && status.ok());
  ASSERT_TRUE(WaitForMatch(*writer, 1, 20.0)) << laser.err();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the reader side of discovery

  sensor_msgs::msg::dds_::LaserScan_ scan;
  scan.angle_min(static_cast<float>(-M_PI / 2));
  scan.angle_max(static_cast<float>(M_PI / 2));
  scan.angle_increment(static_cast<float>(M_PI / 360));
  scan.range_min(0.1f);
  scan.range_max(30.0f);
  scan.ranges().assign(361, 4.0f);  // a circle of 4 m
  scan.ranges()[10] = std::numeric_limits<float>::quiet_NaN();  // REP 117: invalid, dropped
  scan.ranges()[11] = std::numeric_limits<float>::infinity();   // no return
  sensor_msgs::msg::dds_::LaserScan_ broken = scan;
  broken.ranges().resize(100);  // declares 361 beams, carries 100: rejected with a reason
  ASSERT_TRUE((*writer)->write(&broken));
  for (int i = 0; i < 3; ++i) {
    scan.header().stamp().sec(i);
    ASSERT_TRUE((*writer)->write(&scan));
  }
  ASSERT_EQ(laser.waitExit(30.0), 0) << laser.err();
  EXPECT_NE(laser.err().find("declare 361 beams but 100 ranges"), std::string::npos) << laser.err();

  msg::FusionStatus st;
  bool seen = false;
  for (int i = 0; i < 100 && !seen; ++i) {
    dds::SampleInfo info;
    while ((*status)->take_next_sample(&st, &info) == ReturnCode_t::RETCODE_OK)
      if (info.valid_data && st.samples_fused() == 3) seen = true;
    if (!seen) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(seen) << "fusion status never showed 3 fused; fusion stderr:\n" << fusion.err();
  ASSERT_EQ(st.sensors().size(), 1u);
  EXPECT_EQ(st.sensors()[0].sensor_id().to_string(), "ros-front");
  EXPECT_EQ(fusion.stop(), 0);
}

}  // namespace
}  // namespace tessera
