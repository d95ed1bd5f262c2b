// `tessera depth --source ros2`'s loop (dds/Ros2DepthSource.h) against a plain Fast DDS
// publisher playing a ROS 2 depth camera on a robot: CameraInfo and Image on the
// camera's topics, the camera's mount on rt/tf_static, the robot's motion on rt/tf.
// Frames become models posed at the transforms of their own header stamp and carry
// that stamp; frames without matching calibration, with an encoding that is no depth,
// or whose data disagrees with step x height are counted and never published.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <optional>
#include <thread>

#include "Ros2ImagePubSubTypes.h"
#include "Ros2TfPubSubTypes.h"
#include "components/FakeSensorModelSink.h"
#include "dds/DdsContext.h"
#include "dds/Ros2DepthSource.h"
#include "support/TestIds.h"
#include "support/WaitUntil.h"

namespace tessera {
namespace {

using sensor_msgs::msg::dds_::CameraInfo_;
using sensor_msgs::msg::dds_::Image_;

constexpr uint32_t kWidth = 64, kHeight = 48;
constexpr double kWallDepthM = 2.0;


template <class Header>
void SetHeader(Header& h, const std::string& frame, int64_t stamp_ns) {
  h.frame_id(frame);
  h.stamp().sec(static_cast<int32_t>(stamp_ns / 1000000000));
  h.stamp().nanosec(static_cast<uint32_t>(stamp_ns % 1000000000));
}

CameraInfo_ Info(const std::string& frame, uint32_t width, uint32_t height) {
  CameraInfo_ c;
  SetHeader(c.header(), frame, 0);
  c.width(width);
  c.height(height);
  c.k({50.0, 0.0, (width - 1) / 2.0, 0.0, 50.0, (height - 1) / 2.0, 0.0, 0.0, 1.0});
  return c;
}

// A flat wall facing the camera at kWallDepthM, every pixel at the same depth (z).
Image_ Wall16(const std::string& frame, int64_t stamp_ns, uint32_t width = kWidth, uint32_t height = kHeight) {
  Image_ m;
  SetHeader(m.header(), frame, stamp_ns);
  m.width(width);
  m.height(height);
  m.encoding("16UC1");
  m.is_bigendian(0);
  m.step(width * 2);
  const uint16_t mm = static_cast<uint16_t>(kWallDepthM * 1000);
  m.data().resize(static_cast<size_t>(m.step()) * height);
  for (size_t i = 0; i < m.data().size(); i += 2) {
    m.data()[i] = static_cast<uint8_t>(mm & 0xFF);
    m.data()[i + 1] = static_cast<uint8_t>(mm >> 8);
  }
  return m;
}

Image_ Wall32(const std::string& frame, int64_t stamp_ns) {
  Image_ m;
  SetHeader(m.header(), frame, stamp_ns);
  m.width(kWidth);
  m.height(kHeight);
  m.encoding("32FC1");
  m.is_bigendian(0);
  m.step(kWidth * 4);
  const float z = static_cast<float>(kWallDepthM);
  m.data().resize(static_cast<size_t>(m.step()) * kHeight);
  for (size_t i = 0; i < m.data().size(); i += 4) std::memcpy(&m.data()[i], &z, 4);
  return m;
}

tf2_msgs::msg::dds_::TFMessage_ Tf(const std::string& parent, const std::string& child, int64_t stamp_ns, double x_m,
                                    double y_m, double z_m, double yaw_rad) {
  geometry_msgs::msg::dds_::TransformStamped_ t;
  SetHeader(t.header(), parent, stamp_ns);
  t.child_frame_id(child);
  t.transform().translation().x(x_m);
  t.transform().translation().y(y_m);
  t.transform().translation().z(z_m);
  t.transform().rotation().z(std::sin(yaw_rad / 2));
  t.transform().rotation().w(std::cos(yaw_rad / 2));
  tf2_msgs::msg::dds_::TFMessage_ m;
  m.transforms().push_back(t);
  return m;
}

// A camera's optical frame (z along the axis, x right, y down) on its body frame (x
// forward, z up): REP 103's rotation.
tf2_msgs::msg::dds_::TFMessage_ OpticalOnBody(const std::string& body, const std::string& optical) {
  tf2_msgs::msg::dds_::TFMessage_ m = Tf(body, optical, 0, 0.0, 0.0, 0.0, 0.0);
  auto& q = m.transforms()[0].transform().rotation();
  q.x(-0.5);
  q.y(0.5);
  q.z(-0.5);
  q.w(0.5);
  return m;
}

int64_t Ns(double s) { return std::llround(s * 1e9); }

// The robot's side: a participant with the camera's and tf's writers.
class Ros2DepthSource : public ::testing::Test {
 protected:
  void SetUp() override {
    DdsOptions d;
    d.domain_id = ClaimTestDomain();
    d.participant_name = "ros2-camera";
    auto robot = DdsContext::Create(d);
    ASSERT_TRUE(robot.ok()) << robot.error().ToString();
    robot_ = std::move(*robot);
    d.participant_name = "tessera-depth";
    auto tessera = DdsContext::Create(d);
    ASSERT_TRUE(tessera.ok()) << tessera.error().ToString();
    tessera_ = std::move(*tessera);
    auto image = robot_->createWriter(TopicKind::kRos2Image, dds::TypeSupport(new sensor_msgs::msg::dds_::Image_PubSubType()));
    auto info = robot_->createWriter(TopicKind::kRos2CameraInfo,
                                     dds::TypeSupport(new sensor_msgs::msg::dds_::CameraInfo_PubSubType()));
    auto tf = robot_->createWriter(TopicKind::kRos2Tf, dds::TypeSupport(new tf2_msgs::msg::dds_::TFMessage_PubSubType()));
    auto tf_static =
        robot_->createWriter(TopicKind::kRos2TfStatic, dds::TypeSupport(new tf2_msgs::msg::dds_::TFMessage_PubSubType()));
    ASSERT_TRUE(image.ok() && info.ok() && tf.ok() && tf_static.ok());
    image_ = *image;
    info_ = *info;
    tf_ = *tf;
    tf_static_ = *tf_static;
  }

  void TearDown() override { Stop(); }

  // Runs the source on its own participant until it ends or Stop().
  void Start(const Ros2DepthSourceOptions& o) {
    thread_ = std::thread([this, o] {
      result_.emplace(RunRos2DepthSource(*tessera_, o, sink_, nullptr, stop_.get_token()));
      finished_ = true;
    });
  }
  // Waits for the source's readers (the tf readers only in tf mode).
  void WaitForSource(bool transforms) {
    ASSERT_TRUE(WaitForMatch(image_, 1, 20.0));
    ASSERT_TRUE(WaitForMatch(info_, 1, 20.0));
    if (transforms) {
      ASSERT_TRUE(WaitForMatch(tf_, 1, 20.0));
      ASSERT_TRUE(WaitForMatch(tf_static_, 1, 20.0));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the reader side of discovery
  }
  // Writes and leaves the source time to take it: the camera topics keep 5 samples.
  template <class T>
  void Write(dds::DataWriter* w, T sample) {
    ASSERT_TRUE(w->write(&sample));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  // The source's counters once it ended by itself (max_frames) within the timeout.
  Ros2DepthCounters Finish(double timeout_s) {
    const bool ended = WaitUntil(timeout_s, [this] { return finished_.load(); });
    Stop();
    EXPECT_TRUE(ended) << "the source did not reach max_frames";
    EXPECT_TRUE(result_.has_value() && result_->ok()) << (result_ && !result_->ok() ? result_->error().ToString() : "");
    return result_ && result_->ok() ? **result_ : Ros2DepthCounters{};
  }
  void Stop() {
    stop_.request_stop();
    if (thread_.joinable()) thread_.join();
  }

  std::unique_ptr<DdsContext> robot_, tessera_;
  dds::DataWriter *image_ = nullptr, *info_ = nullptr, *tf_ = nullptr, *tf_static_ = nullptr;
  FakeSensorModelSink sink_;  // read after the source's thread has ended
  std::stop_source stop_;
  std::thread thread_;
  std::atomic<bool> finished_{false};
  std::optional<Expected<Ros2DepthCounters>> result_;
};

// The beams a frame of the test camera gives with the default scan options.
int BeamsPerFrame() {
  PinholeIntrinsics k{50.0, 50.0, (kWidth - 1) / 2.0, (kHeight - 1) / 2.0};
  auto s = DepthScanner::Create(kWidth, kHeight, k, DepthScanOptions{});
  return s ? s->geometry().beam_count : -1;
}

TEST_F(Ros2DepthSource, FramesArePosedThroughTfAtTheirHeaderStampAndCarryIt) {
  Ros2DepthSourceOptions o;
  o.sensor_id = "ros-depth";
  o.pose.source = PoseSource::kTf;
  o.pose.lookup.world_frame = "odom";
  o.pose.wait.wait_s = 2.0;
  o.max_frames = 2;
  Start(o);
  WaitForSource(true);

  // The mount (static) and the calibration, before any image.
  Write(tf_static_, Tf("base_link", "camera", 0, 0.2, 0.0, 0.3, 0.1));
  Write(tf_static_, OpticalOnBody("camera", "camera_optical"));  // the images' frame, as drivers name it
  Write(info_, Info("camera_optical", kWidth, kHeight));
  Write(info_, Info("camera_optical", kWidth, kHeight));
  // The first image comes before the motion that brackets its stamp: it waits for it.
  const int64_t first = Ns(10.1), second = Ns(10.25);
  Write(image_, Wall16("camera_optical", first));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  // odom -> base_link driving along x at 1 m/s, facing 0.5 rad, 10 Hz.
  for (int i = 0; i <= 6; ++i) {
    const double t = 9.8 + 0.1 * i;
    Write(tf_, Tf("odom", "base_link", Ns(t), 1.0 + (t - 10.0), 2.0, 0.0, 0.5));
  }
  Write(image_, Wall32("camera_optical", second));
  const Ros2DepthCounters c = Finish(20.0);

  EXPECT_EQ(c.received, 2u);
  EXPECT_EQ(c.published, 2u);
  EXPECT_EQ(c.rejected, 0u);
  EXPECT_EQ(c.no_camera_info, 0u);
  EXPECT_EQ(c.pose.no_transform, 0u);
  EXPECT_EQ(c.pose.tilted, 0u);
  EXPECT_EQ(c.pose.late, 1u);  // the first image, posed once its transforms came
  EXPECT_EQ(c.depth.bad_frames, 0u);
  // Every beam of both frames sees the wall (planar ranges 2 m to 2.4 m).
  const int beams = BeamsPerFrame();
  ASSERT_GT(beams, 0);
  EXPECT_EQ(c.depth.beams_hit, 2u * static_cast<uint64_t>(beams));
  EXPECT_EQ(c.depth.beams_no_data, 0u);

  ASSERT_EQ(sink_.samples.size(), 2u);
  const int64_t stamps[] = {first, second};
  const double xs[] = {1.1, 1.25};
  for (size_t i = 0; i < 2; ++i) {
    const SensorModelSample& s = sink_.samples[i];
    SCOPED_TRACE(i);
    EXPECT_EQ(s.stamp_ns, stamps[i]);
    EXPECT_NEAR(s.T_world_vehicle.x_m, xs[i], 1e-9);
    EXPECT_NEAR(s.T_world_vehicle.y_m, 2.0, 1e-9);
    EXPECT_NEAR(s.T_world_vehicle.yaw_rad, 0.5, 1e-9);
    EXPECT_NEAR(s.T_vehicle_sensor.x_m, 0.2, 1e-9);
    EXPECT_NEAR(s.T_vehicle_sensor.y_m, 0.0, 1e-9);
    EXPECT_NEAR(s.T_vehicle_sensor.yaw_rad, 0.1, 1e-9);
    EXPECT_EQ(s.model.beams().beam_count, beams);
  }
}

TEST_F(Ros2DepthSource, FramesWithoutCalibrationOrDepthOrConsistentSizesAreCountedNotPublished) {
  Ros2DepthSourceOptions o;
  o.sensor_id = "ros-depth";
  o.pose.source = PoseSource::kFixed;
  o.pose.fixed_T_world_vehicle = {3.0, 4.0, 1.0};
  o.pose.lookup.mount = MountSource::kFixed;
  o.pose.lookup.T_vehicle_sensor = {0.1, 0.0, 0.0};
  o.max_frames = 1;
  Start(o);
  WaitForSource(false);

  Write(info_, Info("camera", kWidth, kHeight));
  Write(info_, Info("camera", kWidth, kHeight));
  Write(image_, Wall16("other_camera", Ns(1.0)));                 // no calibration of its frame
  Write(image_, Wall16("camera", Ns(1.1), kWidth / 2, kHeight / 2));  // a calibration of another size
  Image_ colour = Wall16("camera", Ns(1.2));
  colour.encoding("rgb8");
  Write(image_, colour);  // not depth
  Image_ short_data = Wall16("camera", Ns(1.3));
  short_data.data().resize(short_data.data().size() - kWidth * 2);  // step x height says one row more
  Write(image_, short_data);
  Write(image_, Wall16("camera", Ns(1.4)));
  const Ros2DepthCounters c = Finish(20.0);

  EXPECT_EQ(c.received, 5u);
  EXPECT_EQ(c.no_camera_info, 2u);
  EXPECT_EQ(c.rejected, 2u);
  EXPECT_EQ(c.published, 1u);
  EXPECT_EQ(c.camera_info_rejected, 0u);
  ASSERT_EQ(sink_.samples.size(), 1u);
  EXPECT_EQ(sink_.samples[0].stamp_ns, Ns(1.4));
  EXPECT_DOUBLE_EQ(sink_.samples[0].T_world_vehicle.x_m, 3.0);
  EXPECT_DOUBLE_EQ(sink_.samples[0].T_world_vehicle.yaw_rad, 1.0);
  EXPECT_DOUBLE_EQ(sink_.samples[0].T_vehicle_sensor.x_m, 0.1);
}

// sensor_msgs/Image's frame is the optical frame (z along the axis, y down): the scan is
// posed with its axes turned to the body's, or in the body frame the option names.
class Ros2DepthSourceOptical : public Ros2DepthSource {
 protected:
  void Play(const std::string& camera_frame) {
    Ros2DepthSourceOptions o;
    o.sensor_id = "ros-depth";
    o.pose.lookup.world_frame = "odom";
    o.camera_frame = camera_frame;
    o.max_frames = 1;
    Start(o);
    WaitForSource(true);
    Write(tf_static_, Tf("base_link", "camera", 0, 0.2, 0.0, 0.3, 0.0));
    Write(tf_static_, OpticalOnBody("camera", "camera_optical"));
    Write(info_, Info("camera_optical", kWidth, kHeight));
    Write(info_, Info("camera_optical", kWidth, kHeight));
    for (int i = 0; i <= 4; ++i) Write(tf_, Tf("odom", "base_link", Ns(4.8 + 0.1 * i), 1.0, 2.0, 0.0, 0.5));
    Write(image_, Wall16("camera_optical", Ns(5.0)));
  }
};

TEST_F(Ros2DepthSourceOptical, AnImageInItsOpticalFrameIsPosedWithTheBodysAxes) {
  Play("");
  const Ros2DepthCounters c = Finish(20.0);
  EXPECT_EQ(c.published, 1u);
  EXPECT_EQ(c.pose.tilted, 0u);
  ASSERT_EQ(sink_.samples.size(), 1u);
  EXPECT_NEAR(sink_.samples[0].T_vehicle_sensor.x_m, 0.2, 1e-9);
  EXPECT_NEAR(sink_.samples[0].T_vehicle_sensor.yaw_rad, 0.0, 1e-9);
  EXPECT_NEAR(sink_.samples[0].T_world_vehicle.yaw_rad, 0.5, 1e-9);
}

TEST_F(Ros2DepthSourceOptical, ABodyFrameInTheImagesIsRefusedAsTiltedNeverFlattened) {
  // A driver naming the body frame "camera" in its images: turned as optical, it leans
  // 90 degrees, and the frame is refused (the log says to pass --camera-frame).
  Ros2DepthSourceOptions o;
  o.sensor_id = "ros-depth";
  o.pose.lookup.world_frame = "odom";
  o.max_frames = 1;
  Start(o);
  WaitForSource(true);
  Write(tf_static_, Tf("base_link", "camera", 0, 0.2, 0.0, 0.3, 0.0));
  Write(info_, Info("camera", kWidth, kHeight));
  Write(info_, Info("camera", kWidth, kHeight));
  for (int i = 0; i <= 4; ++i) Write(tf_, Tf("odom", "base_link", Ns(4.8 + 0.1 * i), 1.0, 2.0, 0.0, 0.5));
  Write(image_, Wall16("camera", Ns(5.0)));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  Stop();
  ASSERT_TRUE(result_.has_value() && result_->ok());
  EXPECT_EQ((*result_)->received, 1u);
  EXPECT_EQ((*result_)->pose.tilted, 1u);
  EXPECT_TRUE(sink_.samples.empty());
}

TEST_F(Ros2DepthSourceOptical, TheNamedCameraFrameIsWhereTheScanIsPosed) {
  Play("camera");
  const Ros2DepthCounters c = Finish(20.0);
  EXPECT_EQ(c.published, 1u);
  EXPECT_EQ(c.pose.tilted, 0u);
  ASSERT_EQ(sink_.samples.size(), 1u);
  EXPECT_NEAR(sink_.samples[0].T_vehicle_sensor.x_m, 0.2, 1e-9);
  EXPECT_NEAR(sink_.samples[0].T_vehicle_sensor.yaw_rad, 0.0, 1e-9);
  EXPECT_NEAR(sink_.samples[0].T_world_vehicle.yaw_rad, 0.5, 1e-9);
}

}  // namespace
}  // namespace tessera
