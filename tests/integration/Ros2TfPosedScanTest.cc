// `tessera laser --source ros2` on a live robot, in one process: a test robot (plain
// Fast DDS writers, as a ROS 2 robot's nodes appear on the wire) publishes rt/tf,
// rt/tf_static (or rt/odom) and rt/scan; RunRos2ScanSource poses each scan at its
// header stamp through the transform tree. The closed loop drives the simulated car
// park (components/SimWorld) and compares the map fused from the posed models with the
// map fused from the same scans at their true poses.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <mutex>
#include <set>
#include <thread>

#include "Ros2LaserScanPubSubTypes.h"
#include "Ros2OdometryPubSubTypes.h"
#include "Ros2TfPubSubTypes.h"
#include "components/LaserModelBuilder.h"
#include "components/LaserPipeline.h"
#include "components/SimWorld.h"
#include "components/SimulatedLaser.h"
#include "components/VehiclePath.h"
#include "dds/DdsContext.h"
#include "dds/Ros2ScanSource.h"
#include "fusion/GridFuser.h"
#include "fusion/CpuWarp.h"
#include "support/TestIds.h"
#include "support/WaitUntil.h"

namespace tessera {
namespace {

constexpr int64_t kS = 1000000000;
using Stamped = geometry_msgs::msg::dds_::TransformStamped_;

// The models the source publishes, kept; the source's thread writes, the test reads.
class RecordingSink final : public SensorModelSink {
 public:
  Status publish(SensorModelSample s) override {
    std::lock_guard lock(mutex_);
    s.sequence = samples_.size() + 1;
    samples_.push_back(std::move(s));
    count_ = samples_.size();
    return OkStatus();
  }
  void sleepUntil(std::chrono::steady_clock::time_point) override {}
  uint64_t published() const override { return count_; }
  uint64_t writeFailures() const override { return 0; }
  std::vector<SensorModelSample> samples() const {
    std::lock_guard lock(mutex_);
    return samples_;
  }
  // The samples, moved out: a lap's models are hundreds of megabytes to copy.
  std::vector<SensorModelSample> take() {
    std::lock_guard lock(mutex_);
    return std::move(samples_);
  }

 private:
  mutable std::mutex mutex_;
  std::vector<SensorModelSample> samples_;
  std::atomic<uint64_t> count_{0};
};

Transform3 Planar3(const Pose2& p, double z_m = 0.0) {
  return {Eigen::Quaterniond(Eigen::AngleAxisd(p.yaw_rad, Eigen::Vector3d::UnitZ())), {p.x_m, p.y_m, z_m}};
}

Stamped ToMsg(const std::string& parent, const std::string& child, int64_t stamp_ns, const Transform3& T) {
  Stamped t;
  t.header().frame_id(parent);
  t.header().stamp().sec(static_cast<int32_t>(stamp_ns / kS));
  t.header().stamp().nanosec(static_cast<uint32_t>(stamp_ns % kS));
  t.child_frame_id(child);
  t.transform().translation().x(T.translation_m.x());
  t.transform().translation().y(T.translation_m.y());
  t.transform().translation().z(T.translation_m.z());
  t.transform().rotation().x(T.rotation.x());
  t.transform().rotation().y(T.rotation.y());
  t.transform().rotation().z(T.rotation.z());
  t.transform().rotation().w(T.rotation.w());
  return t;
}

sensor_msgs::msg::dds_::LaserScan_ ToMsg(const LaserScan& s, const std::string& frame, int64_t stamp_ns) {
  sensor_msgs::msg::dds_::LaserScan_ m;
  m.header().frame_id(frame);
  m.header().stamp().sec(static_cast<int32_t>(stamp_ns / kS));
  m.header().stamp().nanosec(static_cast<uint32_t>(stamp_ns % kS));
  m.angle_min(static_cast<float>(s.geometry.first_angle_rad));
  m.angle_increment(static_cast<float>(s.geometry.angle_increment_rad));
  m.angle_max(static_cast<float>(s.geometry.first_angle_rad +
                                 s.geometry.angle_increment_rad * (s.geometry.beam_count - 1)));
  m.range_min(static_cast<float>(s.min_range_m));
  m.range_max(static_cast<float>(s.max_range_m));
  m.ranges(s.ranges_m);
  return m;
}

// The robot's side: writers with the QoS ROS 2 gives these topics.
class TestRobot {
 public:
  explicit TestRobot(int domain) {
    DdsOptions o;
    o.domain_id = domain;
    o.participant_name = "test-robot";
    auto ctx = DdsContext::Create(o);
    EXPECT_TRUE(ctx.ok()) << ctx.error().ToString();
    ctx_ = std::move(*ctx);
    tf_ = *ctx_->createWriter(TopicKind::kRos2Tf, dds::TypeSupport(new tf2_msgs::msg::dds_::TFMessage_PubSubType()));
    tf_static_ = *ctx_->createWriter(TopicKind::kRos2TfStatic,
                                     dds::TypeSupport(new tf2_msgs::msg::dds_::TFMessage_PubSubType()));
    odom_ = *ctx_->createWriter(TopicKind::kRos2Odometry,
                                dds::TypeSupport(new nav_msgs::msg::dds_::Odometry_PubSubType()));
    scan_ = *ctx_->createWriter(TopicKind::kRos2Scan,
                                dds::TypeSupport(new sensor_msgs::msg::dds_::LaserScan_PubSubType()));
  }
  // Waits until the source's readers of the moving topics (tf or odom) and scans have
  // matched, then lets the readers' side of discovery settle.
  bool waitForSource(dds::DataWriter* moving) {
    const bool ok = WaitForMatch(moving, 1, 20.0) && WaitForMatch(scan_, 1, 20.0);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    return ok;
  }
  void tf(std::vector<Stamped> t, dds::DataWriter* w = nullptr) {
    tf2_msgs::msg::dds_::TFMessage_ m;
    m.transforms(std::move(t));
    ASSERT_TRUE((w ? w : tf_)->write(&m));
  }
  void tfStatic(std::vector<Stamped> t) { tf(std::move(t), tf_static_); }
  void odom(const std::string& parent, const std::string& child, int64_t stamp_ns, const Transform3& T) {
    nav_msgs::msg::dds_::Odometry_ m;
    const Stamped s = ToMsg(parent, child, stamp_ns, T);
    m.header(s.header());
    m.child_frame_id(child);
    m.pose().pose().position().x(T.translation_m.x());
    m.pose().pose().position().y(T.translation_m.y());
    m.pose().pose().position().z(T.translation_m.z());
    m.pose().pose().orientation(s.transform().rotation());
    ASSERT_TRUE(odom_->write(&m));
  }
  void scan(const sensor_msgs::msg::dds_::LaserScan_& m) {
    auto copy = m;
    ASSERT_TRUE(scan_->write(&copy));
  }
  dds::DataWriter* tfWriter() { return tf_; }
  dds::DataWriter* odomWriter() { return odom_; }

 private:
  std::unique_ptr<DdsContext> ctx_;
  dds::DataWriter *tf_ = nullptr, *tf_static_ = nullptr, *odom_ = nullptr, *scan_ = nullptr;
};

// RunRos2ScanSource on its own participant and thread, into a RecordingSink.
class SourceUnderTest {
 public:
  SourceUnderTest(int domain, Ros2ScanSourceOptions o) {
    DdsOptions d;
    d.domain_id = domain;
    d.participant_name = "laser-under-test";
    auto ctx = DdsContext::Create(d);
    EXPECT_TRUE(ctx.ok());
    ctx_ = std::move(*ctx);
    // 0.1 m radial cells: a lap's 415 models stay a few hundred MB, and sanitizer
    // builds fuse them in seconds; the comparison is between two maps of the same models.
    LaserModelOptions mo;
    mo.model.range_cell_m = 0.1;
    auto builder = LaserModelBuilder::Create(mo);
    EXPECT_TRUE(builder.ok());
    pipeline_ = std::make_unique<LaserPipeline>("robot-laser", std::move(*builder), sink_);
    thread_ = std::jthread([this, o](std::stop_token stop) {
      auto c = RunRos2ScanSource(*ctx_, o, *pipeline_, nullptr, stop);
      std::lock_guard lock(mutex_);
      result_ = std::move(c);
    });
  }
  // Stops the source and returns its counters.
  Ros2ScanCounters stop() {
    thread_.request_stop();
    thread_.join();
    std::lock_guard lock(mutex_);
    EXPECT_TRUE(result_.has_value() && result_->ok()) << (result_ && !result_->ok() ? result_->error().ToString() : "");
    return result_ && result_->ok() ? **result_ : Ros2ScanCounters{};
  }
  RecordingSink& sink() { return sink_; }

 private:
  std::unique_ptr<DdsContext> ctx_;
  RecordingSink sink_;
  std::unique_ptr<LaserPipeline> pipeline_;
  std::mutex mutex_;
  std::optional<Expected<Ros2ScanCounters>> result_;
  std::jthread thread_;  // last: joined before the members it uses go
};

// Occupancy classes as a map user reads them: the log-odds sign, with a dead band
// (0.4 nats, p within 0.40..0.60) for cells with no clear evidence either way.
enum class CellClass { kUnknown, kFree, kOccupied };
CellClass ClassOf(float l) {
  if (std::isnan(l) || std::abs(l) <= 0.4f) return CellClass::kUnknown;
  return l > 0 ? CellClass::kOccupied : CellClass::kFree;
}

// Fusion's own CPU backend, on the calling thread (ctest runs tests side by side).
GridFuser MakeFuser() {
  GridFuserOptions o;
  o.cell_m = 0.25;
  CpuWarpOptions w;
  w.thread_count = 1;
  return GridFuser(o, std::make_unique<CpuWarp>(w));
}

class Ros2TfPosedScan : public ::testing::Test {
 protected:
  void SetUp() override { domain_ = ClaimTestDomain(); }
  // A level laser 0.4 m ahead, 0.1 m left and 0.35 m above base_link, turned 0.05 rad.
  static Pose2 Mount() { return {0.4, 0.1, 0.05}; }
  static Ros2ScanSourceOptions Options() {
    Ros2ScanSourceOptions o;
    o.pose.lookup.world_frame = "map";
    o.pose.lookup.base_frame = "base_link";
    return o;
  }
  static std::vector<Stamped> MountMsg(const Transform3& T = Planar3(Mount(), 0.35)) {
    return {ToMsg("base_link", "laser", 0, T)};
  }
  // A short scan of a wall 5 m ahead, for the tests that only count.
  static sensor_msgs::msg::dds_::LaserScan_ WallScan(int64_t stamp_ns, const std::string& frame = "laser") {
    LaserScan s;
    s.geometry = {-0.5, 0.01, 101, 0.01};
    s.ranges_m.assign(101, 5.0f);
    s.min_range_m = 0.1;
    s.max_range_m = 30.0;
    return ToMsg(s, frame, stamp_ns);
  }
  // map -> odom and odom -> base_link at `stamp_ns`, the vehicle at (x_m, 0, 0) in odom.
  static std::vector<Stamped> RobotAt(int64_t stamp_ns, double x_m) {
    return {ToMsg("map", "odom", stamp_ns, Planar3({0, 0, 0})), ToMsg("odom", "base_link", stamp_ns, Planar3({x_m, 0, 0}))};
  }
  int domain_ = 0;
};

TEST_F(Ros2TfPosedScan, AClosedLoopFusedThroughTfMatchesTheTruePoseMap) {
  const SimWorld world = SimWorld::ParkingLot();
  const VehiclePath path = VehiclePath::DefaultLoop();
  SimulatedLaserOptions lo;  // LMS-291, noise seeded: the same scans every run
  lo.seed = 7;
  // Nothing in the car park is farther than 42 m from the loop: a shorter range keeps
  // each model, and each footprint, to the building.
  lo.max_range_m = 45.0;
  SimulatedLaser laser(world, lo, Mount());
  // Localisation's correction: odom sits off the map by a constant transform, which
  // map -> odom carries and odom -> base_link undoes.
  const Pose2 T_map_odom{3.0, -2.0, 0.2};

  TestRobot robot(domain_);
  SourceUnderTest source(domain_, Options());
  ASSERT_TRUE(robot.waitForSource(robot.tfWriter()));
  robot.tfStatic(MountMsg());

  // tf at 10 Hz (stamps k * 0.1 s), scans half-way between two tf stamps, so each pose
  // is interpolated. One lap of the loop; each scan waits for the source to publish it.
  const int64_t t0_ns = 1'700'000'000 * kS;
  const int steps = static_cast<int>(path.period_s() / 0.1);
  std::vector<Pose2> true_vehicle;  // per published scan
  for (int k = 0; k <= steps; ++k) {
    const int64_t tf_ns = t0_ns + k * kS / 10;
    const Pose2 vehicle = path.at(k * 0.1);
    robot.tf({ToMsg("map", "odom", tf_ns, Planar3(T_map_odom)),
              ToMsg("odom", "base_link", tf_ns, Planar3(T_map_odom.inverse() * vehicle))});
    if (k == 0) continue;
    const double scan_t = k * 0.1 - 0.05;
    const Pose2 at_scan = path.at(scan_t);
    robot.scan(ToMsg(laser.scan(at_scan, scan_t), "laser", tf_ns - kS / 20));
    true_vehicle.push_back(at_scan);
    // Polled finely: WaitUntil's 20 ms would be most of the lap's time.
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (source.sink().published() < true_vehicle.size() && std::chrono::steady_clock::now() < give_up)
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    ASSERT_EQ(source.sink().published(), true_vehicle.size()) << "scan " << k << " was not published";
  }
  const Ros2ScanCounters c = source.stop();
  EXPECT_EQ(c.received, true_vehicle.size());
  EXPECT_EQ(c.pose.no_transform, 0u);
  EXPECT_EQ(c.pose.tilted, 0u);
  EXPECT_EQ(c.transforms.transforms_refused, 0u);

  std::vector<SensorModelSample> posed = source.sink().take();
  ASSERT_EQ(posed.size(), true_vehicle.size());
  GridFuser through_tf = MakeFuser(), truth = MakeFuser();
  double worst_m = 0.0, worst_rad = 0.0;
  for (size_t i = 0; i < posed.size(); ++i) {
    SensorModelSample& s = posed[i];
    s.sensor_id = "laser";
    EXPECT_EQ(s.stamp_ns, t0_ns + static_cast<int64_t>(i + 1) * kS / 10 - kS / 20) << "the model keeps the scan's stamp";
    const Pose2 got = s.T_world_sensor(), want = true_vehicle[i] * Mount();
    worst_m = std::max(worst_m, std::hypot(got.x_m - want.x_m, got.y_m - want.y_m));
    worst_rad = std::max(worst_rad, std::abs(Pose2::NormalizeAngle(got.yaw_rad - want.yaw_rad)));
    ASSERT_TRUE(through_tf.fuse(s).ok());
    s.T_world_vehicle = true_vehicle[i];
    s.T_vehicle_sensor = Mount();
    ASSERT_TRUE(truth.fuse(s).ok());
  }
  // What 10 Hz tf can describe: on the loop's 4 m corners at 2 m/s the turn rate is
  // w = 0.5 rad/s, and where the path passes from a straight into a corner inside a
  // 0.1 s tf interval, the rate jumps and interpolating the angle linearly is off by at
  // most w * 0.1 s / 4 = 0.0125 rad (tf2 does the same). The laser, 0.41 m from
  // base_link, moves 0.41 * 0.0125 = 5.1 mm with it; the chord of a corner lies at most
  // 1.25 mm inside the arc. Bounds: 0.013 rad and 7 mm.
  EXPECT_LT(worst_m, 7e-3);
  EXPECT_LT(worst_rad, 0.013);

  // Every cell either map observed, by class.
  int64_t observed = 0, differ = 0;
  std::set<std::pair<int32_t, int32_t>> keys;
  for (const WorldGrid* g : {&through_tf.grid(), &truth.grid()})
    g->forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk&) { keys.insert({k.cx, k.cy}); });
  constexpr size_t kCells = size_t{WorldGrid::kChunkCells} * WorldGrid::kChunkCells;
  const std::vector<float> unknown(kCells, WorldGrid::kUnknown);
  for (const auto& [cx, cy] : keys) {
    const ChunkKey key{cx, cy};
    const WorldGrid::Chunk* ca = through_tf.grid().findChunk(key);
    const WorldGrid::Chunk* cb = truth.grid().findChunk(key);
    const float* a = ca ? ca->data() : unknown.data();
    const float* b = cb ? cb->data() : unknown.data();
    for (size_t i = 0; i < kCells; ++i) {
      if (std::isnan(a[i]) && std::isnan(b[i])) continue;
      ++observed;
      differ += ClassOf(a[i]) != ClassOf(b[i]) ? 1 : 0;
    }
  }
  std::printf("closed loop: %zu scans, worst pose error %.3g m %.3g rad, %lld of %lld observed cells differ\n",
              posed.size(), worst_m, worst_rad, static_cast<long long>(differ), static_cast<long long>(observed));
  ASSERT_GT(observed, 10000);
  EXPECT_LE(static_cast<double>(differ), 0.005 * static_cast<double>(observed));
}

TEST_F(Ros2TfPosedScan, AScanWhoseTransformsComeAfterItWaitsAndIsPostedLate) {
  TestRobot robot(domain_);
  // The scan must outwait the 50 ms below plus the next tf's trip through DDS, which on
  // a loaded machine (the whole suite beside it) has taken longer than the default
  // 0.2 s: a wait of 5 s tests the same rule without the race.
  Ros2ScanSourceOptions options = Options();
  options.pose.wait.wait_s = 5.0;
  SourceUnderTest source(domain_, options);
  ASSERT_TRUE(robot.waitForSource(robot.tfWriter()));
  robot.tfStatic(MountMsg());
  robot.tf(RobotAt(10 * kS, 0.0));
  robot.scan(WallScan(10 * kS + kS / 20));  // between 10 s and the next tf, not yet sent
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(source.sink().published(), 0u) << "published before its transform arrived";
  robot.tf(RobotAt(10 * kS + kS / 10, 1.0));
  ASSERT_TRUE(WaitUntil(5.0, [&] { return source.sink().published() == 1; }));
  const Ros2ScanCounters c = source.stop();
  EXPECT_EQ(c.pose.late, 1u);
  EXPECT_EQ(c.pose.no_transform, 0u);
  const SensorModelSample s = source.sink().samples().at(0);
  EXPECT_NEAR(s.T_world_vehicle.x_m, 0.5, 1e-9);  // halfway from 0 to 1 m
  EXPECT_NEAR(s.T_vehicle_sensor.x_m, Mount().x_m, 1e-9);
}

TEST_F(Ros2TfPosedScan, AMissingLinkIsCountedAndNothingIsPublished) {
  TestRobot robot(domain_);
  SourceUnderTest source(domain_, Options());
  ASSERT_TRUE(robot.waitForSource(robot.tfWriter()));
  // No base_link -> laser mount: the scan's frame is in no tree.
  robot.tf(RobotAt(10 * kS, 0.0));
  robot.tf(RobotAt(10 * kS + kS / 10, 0.1));
  robot.scan(WallScan(10 * kS + kS / 20));
  std::this_thread::sleep_for(std::chrono::milliseconds(600));  // beyond the 0.2 s wait
  const Ros2ScanCounters c = source.stop();
  EXPECT_EQ(c.received, 1u);
  EXPECT_EQ(c.pose.no_transform, 1u);
  EXPECT_EQ(source.sink().published(), 0u);
}

TEST_F(Ros2TfPosedScan, ATiltedSensorIsRefused) {
  TestRobot robot(domain_);
  SourceUnderTest source(domain_, Options());
  ASSERT_TRUE(robot.waitForSource(robot.tfWriter()));
  // Pitched 10 degrees down: it sees the floor, not a plane of the map.
  robot.tfStatic(MountMsg({Eigen::Quaterniond(Eigen::AngleAxisd(10 * M_PI / 180, Eigen::Vector3d::UnitY())),
                           {0.4, 0.1, 0.35}}));
  robot.tf(RobotAt(10 * kS, 0.0));
  robot.tf(RobotAt(10 * kS + kS / 10, 0.1));
  robot.scan(WallScan(10 * kS + kS / 20));
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  const Ros2ScanCounters c = source.stop();
  EXPECT_EQ(c.received, 1u);
  EXPECT_EQ(c.pose.tilted, 1u);
  EXPECT_EQ(source.sink().published(), 0u);
}

TEST_F(Ros2TfPosedScan, AScanInAHistoryGapIsRefusedNotExtrapolated) {
  TestRobot robot(domain_);
  SourceUnderTest source(domain_, Options());
  ASSERT_TRUE(robot.waitForSource(robot.tfWriter()));
  robot.tfStatic(MountMsg());
  // tf stalls from 10 s to 11 s (beyond the 0.5 s gap limit); scans at 10.5 s and 11 s.
  robot.tf(RobotAt(10 * kS, 0.0));
  robot.tf(RobotAt(11 * kS, 2.0));
  robot.scan(WallScan(10 * kS + kS / 2));
  robot.scan(WallScan(11 * kS));
  ASSERT_TRUE(WaitUntil(5.0, [&] { return source.sink().published() == 1; }));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const Ros2ScanCounters c = source.stop();
  EXPECT_EQ(c.pose.no_transform, 1u);
  const SensorModelSample s = source.sink().samples().at(0);
  EXPECT_EQ(s.stamp_ns, 11 * kS);
  EXPECT_NEAR(s.T_world_vehicle.x_m, 2.0, 1e-9);
}

TEST_F(Ros2TfPosedScan, BadTransformsAreCountedAndOnlyGoodOnesPose) {
  TestRobot robot(domain_);
  SourceUnderTest source(domain_, Options());
  ASSERT_TRUE(robot.waitForSource(robot.tfWriter()));
  robot.tfStatic(MountMsg());
  robot.tf(RobotAt(10 * kS + kS / 10, 1.0));
  // Then a message of bad transforms at 10.15 s, each refused alone: a NaN quaternion, a
  // non-unit one, and a link that would close the loop map -> odom -> base_link -> map.
  std::vector<Stamped> bad = RobotAt(10 * kS + kS * 15 / 100, 0.0);
  bad[1].transform().rotation().w(std::numeric_limits<double>::quiet_NaN());
  bad[0].transform().rotation().w(3.0);
  bad.push_back(ToMsg("base_link", "map", 10 * kS + kS * 15 / 100, Planar3({0, 0, 0})));
  robot.tf(bad);
  robot.tf(RobotAt(10 * kS + kS / 5, 2.0));
  // Posed from 10.1 s and 10.2 s only: the refused 10.15 s samples left no trace.
  robot.scan(WallScan(10 * kS + kS * 15 / 100));
  ASSERT_TRUE(WaitUntil(5.0, [&] { return source.sink().published() == 1; }));
  const Ros2ScanCounters c = source.stop();
  EXPECT_EQ(c.transforms.transforms_refused, 3u);
  EXPECT_NEAR(source.sink().samples().at(0).T_world_vehicle.x_m, 1.5, 1e-9);
}

TEST_F(Ros2TfPosedScan, OdometryPosesARobotThatPublishesNoTf) {
  Ros2ScanSourceOptions o = Options();
  o.pose.source = PoseSource::kOdometry;
  o.pose.lookup.world_frame = "odom";
  o.pose.lookup.mount = MountSource::kFixed;
  o.pose.lookup.T_vehicle_sensor = Mount();
  TestRobot robot(domain_);
  SourceUnderTest source(domain_, o);
  ASSERT_TRUE(robot.waitForSource(robot.odomWriter()));
  robot.odom("odom", "base_link", 10 * kS, Planar3({1.0, 2.0, 0.5}));
  robot.odom("odom", "base_link", 10 * kS + kS / 10, Planar3({1.2, 2.0, 0.5}));
  // The scan names a frame no transform has: with a fixed mount it is not looked up.
  robot.scan(WallScan(10 * kS + kS / 20, "front_laser"));
  ASSERT_TRUE(WaitUntil(5.0, [&] { return source.sink().published() == 1; }));
  source.stop();
  const SensorModelSample s = source.sink().samples().at(0);
  EXPECT_NEAR(s.T_world_vehicle.x_m, 1.1, 1e-9);
  EXPECT_NEAR(s.T_world_vehicle.yaw_rad, 0.5, 1e-9);
  EXPECT_EQ(s.T_vehicle_sensor.x_m, Mount().x_m);
}

}  // namespace
}  // namespace tessera
