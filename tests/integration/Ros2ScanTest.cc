// A ROS 2-typed LaserScan published by a plain Fast DDS writer on rt/scan (as a
// ROS 2 node's /scan appears on the wire) is picked up by `tessera laser --source
// ros2`, modelled, and fused: fusion's status counts it and names the sensor.
#include <gtest/gtest.h>

#include <cmath>

#include "Ros2LaserScanPubSubTypes.h"
#include "Ros2TfPubSubTypes.h"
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


// The command line end to end on a moving robot: `--pose-source tf` (the default),
// frames by option, a scan posed through rt/tf + rt/tf_static is fused; one whose frame
// no transform names is counted no_transform, and the counters reach fusion's
// tessera/fusion_status through tessera/source_status.
TEST_F(Ros2Scan, ScansPosedThroughTfAreFusedAndTheMissedOnesCountedInTheStatus) {
  const fs::path& dir = dir_;
  const std::string& d = domain_;
  TesseraProcess fusion("fusion", {"fusion", "--domain", d}, dir);
  TesseraProcess laser("laser", {"laser", "--source", "ros2", "--sensor-id", "ros-tf", "--domain", d, "--world-frame",
                                 "odom", "--base-frame", "base_footprint", "--tf-wait-s", "0.3"},
                       dir);
  DdsOptions o;
  o.domain_id = domain_id_;
  auto ctx = DdsContext::Create(o);
  ASSERT_TRUE(ctx.ok());
  auto scans = (*ctx)->createWriter(TopicKind::kRos2Scan,
                                    dds::TypeSupport(new sensor_msgs::msg::dds_::LaserScan_PubSubType()));
  auto tf = (*ctx)->createWriter(TopicKind::kRos2Tf, dds::TypeSupport(new tf2_msgs::msg::dds_::TFMessage_PubSubType()));
  auto tf_static = (*ctx)->createWriter(TopicKind::kRos2TfStatic,
                                        dds::TypeSupport(new tf2_msgs::msg::dds_::TFMessage_PubSubType()));
  auto status = (*ctx)->createReader(TopicKind::kFusionStatus, dds::TypeSupport(new msg::FusionStatusPubSubType()));
  ASSERT_TRUE(scans.ok() && tf.ok() && tf_static.ok() && status.ok());
  ASSERT_TRUE(WaitForMatch(*scans, 1, 20.0) && WaitForMatch(*tf, 1, 20.0)) << laser.err();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the reader side of discovery

  const auto transform = [](const std::string& parent, const std::string& child, int32_t sec, double x_m) {
    geometry_msgs::msg::dds_::TransformStamped_ t;
    t.header().frame_id(parent);
    t.header().stamp().sec(sec);
    t.child_frame_id(child);
    t.transform().translation().x(x_m);
    t.transform().rotation().w(1.0);
    return t;
  };
  tf2_msgs::msg::dds_::TFMessage_ mount;
  mount.transforms().push_back(transform("base_footprint", "laser", 0, 0.3));
  ASSERT_TRUE((*tf_static)->write(&mount));
  for (int32_t sec : {100, 101}) {  // 1 s apart would be a gap: 100 s and 100.4 s
    tf2_msgs::msg::dds_::TFMessage_ moving;
    moving.transforms().push_back(transform("odom", "base_footprint", 100, sec == 100 ? 0.0 : 4.0));
    if (sec == 101) moving.transforms()[0].header().stamp().nanosec(400000000u);
    ASSERT_TRUE((*tf)->write(&moving));
  }
  sensor_msgs::msg::dds_::LaserScan_ scan;
  scan.header().frame_id("laser");
  scan.header().stamp().sec(100);
  scan.header().stamp().nanosec(200000000u);
  scan.angle_min(static_cast<float>(-M_PI / 4));
  scan.angle_max(static_cast<float>(M_PI / 4));
  scan.angle_increment(static_cast<float>(M_PI / 180));
  scan.range_min(0.1f);
  scan.range_max(30.0f);
  scan.ranges().assign(91, 4.0f);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE((*scans)->write(&scan));
  auto lost = scan;
  lost.header().frame_id("rear_laser");  // no transform names it
  lost.header().stamp().nanosec(300000000u);
  ASSERT_TRUE((*scans)->write(&lost));

  msg::FusionStatus st;
  bool seen = false;
  for (int i = 0; i < 150 && !seen; ++i) {
    dds::SampleInfo info;
    while ((*status)->take_next_sample(&st, &info) == ReturnCode_t::RETCODE_OK)
      if (info.valid_data && st.samples_fused() == 1 && st.sensors().size() == 1 &&
          st.sensors()[0].source_reported() && st.sensors()[0].source().no_transform() == 1)
        seen = true;
    if (!seen) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(seen) << "fusion never showed 1 fused and 1 no_transform; laser stderr:\n"
                    << laser.err() << "\nfusion stderr:\n"
                    << fusion.err();
  const msg::SensorStat& s = st.sensors()[0];
  EXPECT_EQ(s.sensor_id().to_string(), "ros-tf");
  EXPECT_EQ(s.source().readings_received(), 2u);
  EXPECT_EQ(s.source().readings_published(), 1u);
  EXPECT_TRUE(s.source().transform_seen());
  EXPECT_EQ(s.pose_source().to_string(), "tf");
  // The model carries the scan's stamp.
  EXPECT_EQ(s.last_stamp_ns(), 100 * 1000000000LL + 200000000LL);
  EXPECT_EQ(laser.stop(), 0);
  EXPECT_NE(laser.err().find("no transform names frame 'rear_laser'"), std::string::npos) << laser.err();
  EXPECT_EQ(fusion.stop(), 0);
}

}  // namespace
}  // namespace tessera
