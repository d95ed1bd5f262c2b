#include "fusion/FusionService.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "fusion/FusionStats.h"
#include "fusion/SamplingWarp.h"
#include "support/FusionTestModels.h"

namespace tessera {
namespace {

using testing_models::TestDecoder;
using testing_models::TestModel;

// Records what the service publishes.
class RecordingSink final : public FusionSink {
 public:
  struct Chunk {
    ChunkKey key;
    uint64_t revision;
  };
  bool publishChunk(ChunkKey key, const WorldGrid::Chunk&, double, uint64_t revision, int64_t) override {
    chunks.push_back({key, revision});
    return true;
  }
  void retireChunk(ChunkKey key) override { retired.push_back(key); }
  MapUpdateWrite publishMapUpdate(const MapUpdate& u) override {
    map_updates.push_back(u);
    return {100, true};
  }
  bool publishWindow(const std::vector<int8_t>& raster, const RollingWindow& w, int64_t, int64_t) override {
    ++windows;
    window_bounds.push_back(w.bounds());
    last_window_raster = raster;
    return true;
  }
  bool publishWindowUpdate(const std::vector<int8_t>&, const RasterRect&, int64_t) override {
    ++window_updates;
    return true;
  }
  void publishSensorStatus(const std::string&, int64_t, const SensorStatReport& s) override {
    sensor_status.push_back(s);
  }
  void publishFusionStatus(const FusionStatusReport& s) override { fusion_status.push_back(s); }
  void note(const std::string& line) override { notes.push_back(line); }
  // One vehicle's rt/<vehicle>/map publications, newest last.
  struct VehicleMaps {
    std::vector<CellBounds> bounds;
    std::vector<int8_t> raster;  // the newest
    int updates = 0;
  };
  bool openVehicleWindow(const std::string& vehicle) override {
    opened.push_back(vehicle);
    return true;
  }
  bool publishVehicleWindow(const std::string& vehicle, const std::vector<int8_t>& raster, const RollingWindow& w,
                            int64_t, int64_t) override {
    vehicle_maps[vehicle].bounds.push_back(w.bounds());
    vehicle_maps[vehicle].raster = raster;
    return true;
  }
  bool publishVehicleWindowUpdate(const std::string& vehicle, const std::vector<int8_t>&, const RasterRect&,
                                  int64_t) override {
    ++vehicle_maps[vehicle].updates;
    return true;
  }
  std::vector<std::string> opened;
  std::map<std::string, VehicleMaps> vehicle_maps;
  std::vector<CellBounds> window_bounds;
  std::vector<int8_t> last_window_raster;

  std::vector<Chunk> chunks;
  std::vector<ChunkKey> retired;
  std::vector<MapUpdate> map_updates;
  int windows = 0, window_updates = 0;
  std::vector<SensorStatReport> sensor_status;
  std::vector<FusionStatusReport> fusion_status;
  std::vector<std::string> notes;
};

constexpr WriterKey kWriterA{1}, kWriterB{2};

// One beam of 4 radial cells of 1 m from the world origin: world cell (4, 0) of
// 0.5 m lies inside it (as in GridFuserTest).
std::unique_ptr<TestModel> Model(const std::string& id, uint64_t seq, float v) {
  auto m = std::make_unique<TestModel>();
  m->sample.sensor_id = id;
  m->sample.sequence = seq;
  m->sample.model = PolarModel({0.0, 0.0, 1, M_PI / 2}, {0.0, 1.0, 4});
  for (int i = 0; i < 4; ++i) m->sample.model.at(0, i) = v;
  return m;
}

// SamplingWarp, except for models whose first cell holds kFailWarp: those fail as a
// backend that lost its device would.
constexpr float kFailWarp = 0.25f;
class FailingWarp final : public WarpBackend {
 public:
  std::string_view name() const override { return "failing"; }
  Status warp(const PolarModel& model, const Pose2& T_world_sensor, GridPatch& out) override {
    if (model.at(0, 0) == kFailWarp) return MakeError(ErrorKind::kEnvironment, "test: warp failed");
    return inner_.warp(model, T_world_sensor, out);
  }

 private:
  SamplingWarp inner_;
};

class FusionServiceTest : public ::testing::Test {
 protected:
  std::unique_ptr<FusionService> Make(OverflowMode overflow = OverflowMode::kAuto,
                                      std::unique_ptr<WarpBackend> lane = nullptr) {
    FusionServiceOptions o;
    o.fuser.cell_m = 0.5;
    o.overflow = overflow;
    o.max_batch = max_batch_;
    EXPECT_TRUE(o.validate().ok());
    std::vector<std::unique_ptr<WarpBackend>> lanes;
    lanes.push_back(lane ? std::move(lane) : std::make_unique<SamplingWarp>());
    FusionClock clock{[this] { return wall_ns_; }, [this] { return mono_ns_; }};
    return std::make_unique<FusionService>(o, std::move(lanes), decoder_, sink_, clock);
  }
  void Accept(FusionService& s, const std::string& id, uint64_t seq, float v = 1.0f,
              const WriterKey& writer = kWriterA) {
    s.accept(id, seq, writer, Model(id, seq, v), wall_ns_, mono_ns_);
  }

  int64_t wall_ns_ = 1'000'000'000'000, mono_ns_ = 5'000'000'000;
  size_t max_batch_ = FusionService::kDefaultMaxBatch;
  TestDecoder decoder_;
  RecordingSink sink_;
};

TEST_F(FusionServiceTest, SequenceGapsAreCountedAndMakeTheSensorNewestWins) {
  auto s = Make();
  Accept(*s, "a", 1);
  Accept(*s, "a", 2);
  Accept(*s, "b", 1);
  Accept(*s, "b", 2);
  EXPECT_EQ(s->policy("a"), OverflowPolicy::kBackPressure);
  EXPECT_EQ(s->takeBudget("a"), 6u);  // capacity 8, 2 queued: back-pressure takes only its room

  Accept(*s, "a", 5);  // 3 and 4 were dropped by the sensor itself
  EXPECT_EQ(s->stats().sensors.at("a").source_gaps, 2u);
  EXPECT_EQ(s->policy("a"), OverflowPolicy::kNewestWins);
  EXPECT_EQ(s->takeBudget("a"), FusionService::kNewestWinsPerPass);
  ASSERT_EQ(sink_.notes.size(), 1u);
  EXPECT_EQ(sink_.notes[0], "sensor 'a' drops models itself (sequence 5 after 2): newest-wins");

  Accept(*s, "a", 1);  // a restart, not a gap
  EXPECT_EQ(s->stats().sensors.at("a").source_gaps, 2u);
  Accept(*s, "a", 3);
  EXPECT_EQ(s->stats().sensors.at("a").source_gaps, 3u);
  EXPECT_EQ(s->stats().sensors.at("b").source_gaps, 0u);
  EXPECT_EQ(s->policy("b"), OverflowPolicy::kBackPressure);
  EXPECT_EQ(s->stats().received, 7u);
  EXPECT_EQ(s->stats().sensors.at("a").received, 5u);
}

TEST_F(FusionServiceTest, GapsUnderForcedBackPressureAreCountedButKeepThePolicy) {
  auto s = Make(OverflowMode::kBackPressure);
  Accept(*s, "a", 1);
  Accept(*s, "a", 10);
  EXPECT_EQ(s->stats().sensors.at("a").source_gaps, 8u);
  EXPECT_EQ(s->policy("a"), OverflowPolicy::kBackPressure);
  EXPECT_TRUE(sink_.notes.empty());
}

TEST_F(FusionServiceTest, WaitingModelsAreFusedInBatchesOfAtMostEightRoundRobin) {
  auto s = Make();
  for (uint64_t seq = 1; seq <= 6; ++seq) Accept(*s, "a", seq);
  for (uint64_t seq = 1; seq <= 5; ++seq) Accept(*s, "b", seq);
  EXPECT_EQ(s->queued(), 11u);
  EXPECT_EQ(s->fuseBatch(), FusionService::kDefaultMaxBatch);
  EXPECT_EQ(s->queued(), 3u);
  EXPECT_EQ(s->stats().fused, 8u);
  EXPECT_EQ(s->stats().sensors.at("a").fused, 4u);  // round robin: a, b, a, b, ...
  EXPECT_EQ(s->stats().sensors.at("b").fused, 4u);
  EXPECT_EQ(s->fuseBatch(), 3u);
  EXPECT_EQ(s->fuseBatch(), 0u);
  const FusionStats st = s->stats();
  EXPECT_EQ(st.fused, 11u);
  EXPECT_EQ(st.rejected, 0u);
  EXPECT_EQ(st.sensors.at("a").max_queue_depth, 6u);
}

// A GPU takes larger batches (--max-batch): that many at once, round robin, in order.
TEST_F(FusionServiceTest, ALargerMaxBatchTakesThatManyModelsAtOnce) {
  max_batch_ = 24;
  auto s = Make();
  for (uint64_t seq = 1; seq <= 8; ++seq)  // each sensor's queue full (capacity 8)
    for (const char* id : {"a", "b", "c", "d"}) Accept(*s, id, seq);
  EXPECT_EQ(s->fuseBatch(), 24u);
  for (const char* id : {"a", "b", "c", "d"}) EXPECT_EQ(s->stats().sensors.at(id).fused, 6u) << id;
  EXPECT_EQ(s->fuseBatch(), 8u);
  EXPECT_EQ(s->stats().fused, 32u);
  EXPECT_EQ(s->stats().rejected, 0u);
  FusionServiceOptions o;
  for (size_t bad : {size_t{0}, FusionService::kMaxBatchLimit + 1}) {
    o.max_batch = bad;
    const Status st = o.validate();
    ASSERT_FALSE(st.ok()) << bad;
    EXPECT_NE(st.error().message.find("max_batch"), std::string::npos);
  }
}

TEST_F(FusionServiceTest, AModelReachesTheGridAndItsDeltaIsPublished) {
  auto s = Make();
  Accept(*s, "a", 1, 2.0f);
  ASSERT_EQ(s->fuseBatch(), 1u);
  EXPECT_FLOAT_EQ(s->fuser().grid().get(4, 0), 2.0f);

  s->publishGrid();
  ASSERT_FALSE(sink_.chunks.empty());
  const auto home = std::find_if(sink_.chunks.begin(), sink_.chunks.end(),
                                 [](const RecordingSink::Chunk& c) { return c.key == ChunkKey{0, 0}; });
  ASSERT_NE(home, sink_.chunks.end());
  // A copy: the publications below grow sink_.chunks, which moves its elements.
  const uint64_t home_revision = home->revision;
  ASSERT_EQ(sink_.map_updates.size(), 1u);
  const MapUpdate& u = sink_.map_updates[0];
  EXPECT_EQ(u.session_id, s->sessionId());
  EXPECT_NE(u.session_id, 0u);
  EXPECT_EQ(u.sequence, 1u);
  EXPECT_DOUBLE_EQ(u.cell_m, 0.5);
  ASSERT_EQ(u.chunks.size(), sink_.chunks.size());  // every published chunk changed
  const auto delta = std::find_if(u.chunks.begin(), u.chunks.end(),
                                  [](const ChunkDelta& d) { return d.key == ChunkKey{0, 0}; });
  ASSERT_NE(delta, u.chunks.end());
  EXPECT_EQ(delta->revision, home_revision);  // the same publication as tessera/grid's
  EXPECT_EQ(delta->previous_revision, 0u);
  EXPECT_FLOAT_EQ(delta->delta[4], 2.0f);  // cell (4, 0): row 0, column 4
  EXPECT_TRUE(delta->newlyObserved(4, 0));
  EXPECT_EQ(sink_.windows, 1);  // the window was placed: a full rt/map first

  // Nothing changed: nothing published.
  const size_t chunks_before = sink_.chunks.size();
  s->publishGrid();
  EXPECT_EQ(sink_.chunks.size(), chunks_before);
  EXPECT_EQ(sink_.map_updates.size(), 1u);

  Accept(*s, "a", 2, 1.0f);
  ASSERT_EQ(s->fuseBatch(), 1u);
  EXPECT_FLOAT_EQ(s->fuser().grid().get(4, 0), 3.0f);
  s->publishGrid();
  ASSERT_EQ(sink_.map_updates.size(), 2u);
  const MapUpdate& u2 = sink_.map_updates[1];
  EXPECT_EQ(u2.sequence, 2u);
  const auto delta2 = std::find_if(u2.chunks.begin(), u2.chunks.end(),
                                   [](const ChunkDelta& d) { return d.key == ChunkKey{0, 0}; });
  ASSERT_NE(delta2, u2.chunks.end());
  EXPECT_EQ(delta2->previous_revision, home_revision);
  EXPECT_FLOAT_EQ(delta2->delta[4], 1.0f);
  EXPECT_FALSE(delta2->newlyObserved(4, 0));
  EXPECT_GT(sink_.window_updates, 0);  // rt/map_updates for the changed chunks
  const FusionStats st = s->stats();
  EXPECT_EQ(st.world_update_samples, 2u);
  EXPECT_EQ(st.world_update_bytes, 200u);
}

// Two vehicles 3 km apart: eviction keeps what is near either of them, not only near
// the one that moved last; a vehicle silent for longer than evict_anchor_idle_s no
// longer holds its area.
TEST_F(FusionServiceTest, EvictionKeepsWhatIsNearAnyVehicleHeardLately) {
  FusionServiceOptions o;
  o.fuser.cell_m = 0.5;  // 32 m chunks
  o.evict_radius_m = 100.0;
  o.evict_anchor_idle_s = 60.0;
  ASSERT_TRUE(o.validate().ok());
  std::vector<std::unique_ptr<WarpBackend>> lanes;
  lanes.push_back(std::make_unique<SamplingWarp>());
  FusionClock clock{[this] { return wall_ns_; }, [this] { return mono_ns_; }};
  FusionService s(o, std::move(lanes), decoder_, sink_, clock);
  uint64_t seq_a = 0;
  auto at = [&](const std::string& id, uint64_t seq, double x_m, double y_m) {
    auto m = Model(id, seq, 1.0f);
    m->sample.T_world_vehicle = {x_m, y_m, 0.0};
    s.accept(id, seq, id == "a" ? kWriterA : kWriterB, std::move(m), wall_ns_, mono_ns_);
    while (s.fuseBatch() > 0) {
    }
  };
  // The model's cells lie 2-4 m east of the vehicle: cell (ix, iy) with 0.5 m cells.
  auto observed = [&](double x_m, double y_m) {
    return !std::isnan(s.fuser().grid().get(static_cast<int64_t>((x_m + 2.2) / 0.5), static_cast<int64_t>(y_m / 0.5)));
  };
  at("b", 1, 0.0, 3000.0);  // vehicle B, parked
  // Vehicle A drives 25 chunks east, one model every 40 m: its first chunks fall
  // behind it by more than the radius, and enough of them (16) to be evicted.
  auto drive = [&](double from_x_m) {
    for (int k = 0; k < 25; ++k) {
      at("a", ++seq_a, from_x_m + 40.0 * k, 0.0);
      mono_ns_ += 100'000'000;
      s.publishGrid();
    }
  };
  drive(0.0);
  EXPECT_FALSE(observed(0.0, 0.0));    // far behind A, far from B: evicted
  EXPECT_TRUE(observed(960.0, 0.0));   // A's last pose
  EXPECT_TRUE(observed(0.0, 3000.0));  // B's: kept although B did not move last
  EXPECT_GT(s.stats().chunks_evicted, 15u);

  // B falls silent beyond the idle time; A drives on: B's area is let go.
  mono_ns_ += 61'000'000'000;
  drive(2000.0);
  EXPECT_FALSE(observed(0.0, 3000.0));
  EXPECT_TRUE(observed(2960.0, 0.0));
  const auto retired_b = std::find(sink_.retired.begin(), sink_.retired.end(),
                                   WorldGrid::ChunkOf(static_cast<int64_t>(2.2 / 0.5), static_cast<int64_t>(3000.0 / 0.5)));
  EXPECT_NE(retired_b, sink_.retired.end());  // unregistered on tessera/grid too
}

// A status always finds everything fused published: samples fused just before a
// status that comes between two grid publications go out first.
TEST_F(FusionServiceTest, AStatusFollowsThePublicationOfEverythingFused) {
  FusionServiceOptions o;
  o.fuser.cell_m = 0.5;
  o.publish_hz = 4.0;  // grid every 250 ms
  o.status_hz = 5.0;   // status every 200 ms
  std::vector<std::unique_ptr<WarpBackend>> lanes;
  lanes.push_back(std::make_unique<SamplingWarp>());
  FusionClock clock{[this] { return wall_ns_; }, [this] { return mono_ns_; }};
  FusionService s(o, std::move(lanes), decoder_, sink_, clock);
  const int64_t t0 = mono_ns_;
  s.start(t0);
  s.publishDue(t0);  // the first status
  Accept(s, "a", 1, 1.0f);
  ASSERT_EQ(s.fuseBatch(), 1u);
  mono_ns_ = t0 + 200'000'000;  // the status is due, the grid is not (250 ms)
  s.publishDue(mono_ns_);
  ASSERT_FALSE(sink_.fusion_status.empty());
  const FusionStatusReport& st = sink_.fusion_status.back();
  EXPECT_EQ(st.samples_fused, 1u);
  EXPECT_EQ(st.samples_fused_published, st.samples_fused);
  EXPECT_FALSE(sink_.map_updates.empty());  // the delta went out with it
}

TEST(FusionServiceOptions, RefuseABadEvictionIdleTime) {
  FusionServiceOptions o;
  for (double bad : {0.0, -1.0, std::nan(""), 1e7}) {
    o.evict_anchor_idle_s = bad;
    EXPECT_NE(o.validate().error().message.find("evict_anchor_idle_s"), std::string::npos) << bad;
  }
}

TEST_F(FusionServiceTest, AnUndecodableModelIsRejectedAndTheRestFused) {
  auto s = Make();
  auto bad = Model("a", 1, 1.0f);
  bad->malformed = true;
  s->accept("a", 1, kWriterA, std::move(bad), wall_ns_, mono_ns_);
  Accept(*s, "a", 2);
  EXPECT_EQ(s->fuseBatch(), 2u);
  const FusionStats st = s->stats();
  EXPECT_EQ(st.fused, 1u);
  EXPECT_EQ(st.rejected, 1u);
  EXPECT_EQ(st.sensors.at("a").rejected, 1u);
  EXPECT_NE(s->lastError().find("test: malformed"), std::string::npos);
  ASSERT_EQ(sink_.notes.size(), 1u);
  EXPECT_EQ(sink_.notes[0].rfind("rejected sample: ", 0), 0u);
  s->rejectUnreadable("unreadable");
  EXPECT_EQ(s->stats().received, 3u);
  EXPECT_EQ(s->stats().rejected, 2u);
}

// Each rejection lands in one reason, and samples_rejected is their sum: a stamp too
// far ahead is kOutOfRange like a pose off the world, yet it broke the stamp rule.
TEST_F(FusionServiceTest, EachRejectionIsCountedUnderItsReason) {
  auto s = Make(OverflowMode::kAuto, std::make_unique<FailingWarp>());
  const int64_t stamp = wall_ns_ - 3'000'000;  // 3 ms old when fused
  const auto accept = [&](uint64_t seq, auto change) {
    auto m = Model("a", seq, 1.0f);
    m->sample.stamp_ns = stamp;
    change(*m);
    s->accept("a", seq, kWriterA, std::move(m), wall_ns_, mono_ns_);
    EXPECT_EQ(s->fuseBatch(), 1u);
  };
  const auto as_is = [](TestModel&) {};
  accept(1, as_is);                                                           // fused
  accept(2, [](TestModel& m) { m.malformed = true; });                        // undecodable
  accept(3, [](TestModel& m) { m.sample.T_world_vehicle.x_m = NAN; });        // invalid
  accept(4, as_is);                                                           // fused
  accept(4, as_is);                                                           // out of order: repeated sequence
  accept(5, [&](TestModel& m) { m.sample.stamp_ns = stamp + 7200'000'000'000; });  // out of order: stamp leap
  accept(6, [](TestModel& m) { m.sample.model.at(0, 0) = kFailWarp; });      // other: the warp failed
  s->publishStatus(mono_ns_);
  ASSERT_EQ(sink_.fusion_status.size(), 1u);
  const FusionStatusReport& st = sink_.fusion_status[0];
  ASSERT_EQ(st.sensors.size(), 1u);
  const SensorStatReport& a = st.sensors[0];
  const auto by = [&](RejectReason r) { return a.rejected_by_reason[static_cast<size_t>(r)]; };
  EXPECT_EQ(a.samples_fused, 2u);
  EXPECT_EQ(by(RejectReason::kUndecodable), 1u);
  EXPECT_EQ(by(RejectReason::kInvalid), 1u);
  EXPECT_EQ(by(RejectReason::kOutOfOrder), 2u);
  EXPECT_EQ(by(RejectReason::kOther), 1u);
  EXPECT_EQ(a.samples_rejected, 5u);
  EXPECT_EQ(st.samples_rejected, 5u);

  // The two fused samples were 3 ms old: both in le 5 ms and above, none below.
  ASSERT_EQ(st.histogram_bounds_ms.size(), LatencyHistogram::kBucketBoundsMs.size());
  EXPECT_EQ(st.histogram_bounds_ms[2], 5.0);
  EXPECT_EQ(st.latency_buckets, (std::vector<uint64_t>{0, 0, 2, 2, 2, 2, 2, 2, 2, 2, 2}));
  EXPECT_EQ(st.latency_count, 2u);
  EXPECT_NEAR(st.latency_sum_ms, 6.0, 1e-9);
  ASSERT_EQ(st.warp_buckets.size(), st.histogram_bounds_ms.size() + 1);
  EXPECT_GE(st.warp_count, 2u);
  EXPECT_EQ(st.warp_buckets.back(), st.warp_count);
  EXPECT_EQ(st.queue_depth, 0u);
}

TEST_F(FusionServiceTest, StatusCarriesEverySensorAndHealthChangesArePublished) {
  auto s = Make();
  Accept(*s, "a", 1, 1.0f, kWriterA);
  Accept(*s, "b", 1, 1.0f, kWriterB);
  s->fuseBatch();
  s->publishStatus(mono_ns_);
  ASSERT_EQ(sink_.fusion_status.size(), 1u);
  const FusionStatusReport& st = sink_.fusion_status[0];
  EXPECT_EQ(st.fusion_id, "fusion");
  EXPECT_EQ(st.samples_received, 2u);
  EXPECT_EQ(st.samples_fused, 2u);
  EXPECT_EQ(st.session_id, s->sessionId());
  ASSERT_EQ(st.sensors.size(), 2u);
  EXPECT_EQ(st.sensors[0].sensor_id, "a");
  EXPECT_EQ(st.sensors[0].overflow, "back-pressure");
  EXPECT_EQ(st.sensors_stale, 0u);
  EXPECT_EQ(sink_.sensor_status.size(), 2u);  // one tessera/sensor_status per sensor too

  // b's writer loses its liveliness: the next health check publishes b alone.
  s->checkHealth(mono_ns_);
  sink_.sensor_status.clear();
  s->onLiveliness(kWriterB, false);
  s->checkHealth(mono_ns_);
  ASSERT_EQ(sink_.sensor_status.size(), 1u);
  EXPECT_EQ(sink_.sensor_status[0].sensor_id, "b");
  EXPECT_TRUE(sink_.sensor_status[0].stale);
  EXPECT_NE(std::find(sink_.notes.begin(), sink_.notes.end(), "sensor 'b' is stale: liveliness lost"),
            sink_.notes.end());
}

TEST_F(FusionServiceTest, StatusCarriesTheLastFusedPosesAndFieldOfView) {
  auto s = Make();
  s->publishStatus(mono_ns_);
  Accept(*s, "a", 1);
  s->publishStatus(mono_ns_);  // received, not fused yet: no pose
  ASSERT_EQ(sink_.fusion_status.back().sensors.size(), 1u);
  EXPECT_FALSE(sink_.fusion_status.back().sensors[0].pose_known);

  // A second model, mounted 1 m ahead and turned left, on a vehicle at (10, 20)
  // facing north: the status shows the last one fused.
  auto m = Model("a", 2, 1.0f);
  m->sample.T_world_vehicle = {10.0, 20.0, M_PI / 2};
  m->sample.T_vehicle_sensor = {1.0, 0.0, M_PI / 2};
  m->sample.model = PolarModel({-0.5, 0.25, 5, 0.1}, {0.0, 1.0, 4});  // beams -0.5 .. 0.5 rad
  s->accept("a", 2, kWriterA, std::move(m), wall_ns_, mono_ns_);
  s->fuseBatch();
  s->publishStatus(mono_ns_);
  const SensorStatReport& a = sink_.fusion_status.back().sensors[0];
  ASSERT_TRUE(a.pose_known);
  EXPECT_DOUBLE_EQ(a.T_world_vehicle.x_m, 10.0);
  EXPECT_DOUBLE_EQ(a.T_world_vehicle.yaw_rad, M_PI / 2);
  EXPECT_NEAR(a.T_world_sensor.x_m, 10.0, 1e-12);
  EXPECT_NEAR(a.T_world_sensor.y_m, 21.0, 1e-12);
  EXPECT_NEAR(std::abs(a.T_world_sensor.yaw_rad), M_PI, 1e-12);  // north, then left: west
  EXPECT_NEAR(a.fov_first_angle_rad, -0.55, 1e-12);
  EXPECT_NEAR(a.fov_span_rad, 1.1, 1e-12);
  EXPECT_DOUBLE_EQ(a.max_range_m, 4.0);
}

std::vector<int64_t> Flat(const std::vector<CellBounds>& v) {
  std::vector<int64_t> out;
  for (const CellBounds& b : v) out.insert(out.end(), {b.min_x, b.min_y, b.max_x, b.max_y});
  return out;
}

// The value rt/<vehicle>/map holds for world cell (ix, iy), or -2 outside its window.
int CellOf(const RecordingSink::VehicleMaps& m, int64_t ix, int64_t iy) {
  const CellBounds& b = m.bounds.back();
  if (ix < b.min_x || ix >= b.max_x || iy < b.min_y || iy >= b.max_y) return -2;
  return m.raster.at(static_cast<size_t>((iy - b.min_y) * (b.max_x - b.min_x) + (ix - b.min_x)));
}

TEST_F(FusionServiceTest, EachNamedVehicleGetsAWindowFollowingItsOwnPoses) {
  constexpr WriterKey kWriterC{3}, kWriterD{4};
  // Runs the same models through a service; with `named`, the writers name their vehicles.
  auto run = [&](RecordingSink& sink, bool named) {
    FusionServiceOptions o;
    o.fuser.cell_m = 0.5;  // the default 60 m x 30 m window: 120 x 60 cells
    EXPECT_TRUE(o.validate().ok());
    std::vector<std::unique_ptr<WarpBackend>> lanes;
    lanes.push_back(std::make_unique<SamplingWarp>());
    FusionClock clock{[this] { return wall_ns_; }, [this] { return mono_ns_; }};
    auto s = std::make_unique<FusionService>(o, std::move(lanes), decoder_, sink, clock);
    if (named) {
      s->onWriterUserData(kWriterA, "tessera.vehicle=a");
      s->onWriterUserData(kWriterB, "tessera.vehicle=b");
      s->onWriterUserData(kWriterC, "tessera.vehicle=9lives");  // not a name token: malformed
      s->onWriterUserData(kWriterD, "another program's user data");  // no vehicle, not malformed
    }
    auto at = [&](const std::string& id, const WriterKey& w, uint64_t seq, double x_m, double y_m) {
      auto m = Model(id, seq, 2.0f);
      m->sample.T_world_vehicle = {x_m, y_m, 0.0};
      s->accept(id, seq, w, std::move(m), wall_ns_, mono_ns_);
      while (s->fuseBatch() > 0) {
      }
    };
    at("a1", kWriterA, 1, 0.0, 0.0);        // vehicle a at the origin
    at("b1", kWriterB, 1, 1000.0, 500.0);   // vehicle b, far away
    at("c1", kWriterC, 1, -500.0, 0.0);     // malformed: follows no vehicle
    at("d1", kWriterD, 1, 500.0, -500.0);   // no vehicle
    s->publishGrid();
    s->publishMap(wall_ns_);
    return s;
  };
  RecordingSink plain;
  run(plain, false);
  auto s = run(sink_, true);

  EXPECT_EQ(sink_.opened, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(s->vehicleCount(), 2u);
  EXPECT_EQ(s->vehicleTagsMalformed(), 1u);
  // The same counters in the stats fusion writes (--stats-json).
  const nlohmann::json vehicles = ToJson(s->stats())["vehicles"];
  EXPECT_EQ(vehicles["count"], 2);
  EXPECT_EQ(vehicles["tags_malformed"], 1);
  EXPECT_EQ(vehicles["samples_refused"], 0);
  ASSERT_EQ(sink_.vehicle_maps.size(), 2u);
  // The model's cells lie 2-4 m east of the vehicle: world cell (x/0.5 + 4, y/0.5).
  const RecordingSink::VehicleMaps& a = sink_.vehicle_maps.at("a");
  const RecordingSink::VehicleMaps& b = sink_.vehicle_maps.at("b");
  EXPECT_EQ(a.bounds.back().max_x - a.bounds.back().min_x, 120);
  EXPECT_GT(CellOf(a, 4, 0), 50);       // a's own observed cell, occupied
  EXPECT_EQ(CellOf(a, 2004, 1000), -2);  // b's lies outside a's window
  EXPECT_GT(CellOf(b, 2004, 1000), 50);
  EXPECT_EQ(CellOf(b, 4, 0), -2);
  EXPECT_EQ(Flat({s->vehicleWindow("a")->bounds()}), Flat({a.bounds.back()}));
  EXPECT_EQ(s->vehicleWindow("c"), nullptr);

  // rt/map is what it was without vehicle names: the newest pose of any sensor (d's).
  EXPECT_EQ(sink_.windows, plain.windows);
  ASSERT_FALSE(sink_.window_bounds.empty());
  EXPECT_EQ(Flat(sink_.window_bounds), Flat(plain.window_bounds));
  EXPECT_EQ(sink_.last_window_raster, plain.last_window_raster);
  EXPECT_TRUE(plain.opened.empty());
  const CellBounds& main = sink_.window_bounds.back();
  EXPECT_TRUE(main.min_x <= 1004 && 1004 < main.max_x && main.min_y <= -1000 && -1000 < main.max_y);

  // Vehicle a drives 100 m east: its window moves (a whole map again), b's stays.
  const size_t b_maps = b.bounds.size();
  auto m = Model("a1", 2, 2.0f);
  m->sample.T_world_vehicle = {100.0, 0.0, 0.0};
  s->accept("a1", 2, kWriterA, std::move(m), wall_ns_, mono_ns_);
  s->fuseBatch();
  s->publishGrid();
  const RecordingSink::VehicleMaps& a2 = sink_.vehicle_maps.at("a");
  EXPECT_GT(CellOf(a2, 204, 0), 50);
  EXPECT_EQ(CellOf(a2, 4, 0), -2);
  EXPECT_EQ(sink_.vehicle_maps.at("b").bounds.size(), b_maps);
}

TEST_F(FusionServiceTest, VehiclesBeyondTheBoundAreFusedWithoutAWindow) {
  auto s = Make();
  for (size_t k = 0; k <= FusionService::kMaxVehicles; ++k) {
    WriterKey w{};
    w[0] = 7;
    w[1] = static_cast<uint8_t>(k);
    const std::string id = "s" + std::to_string(k);
    s->onWriterUserData(w, "tessera.vehicle=v" + std::to_string(k));
    s->accept(id, 1, w, Model(id, 1, 1.0f), wall_ns_, mono_ns_);
    while (s->fuseBatch() > 0) {
    }
  }
  EXPECT_EQ(s->vehicleCount(), FusionService::kMaxVehicles);
  EXPECT_EQ(s->vehicleSamplesRefused(), 1u);
  EXPECT_EQ(ToJson(s->stats())["vehicles"]["samples_refused"], 1);
  EXPECT_EQ(s->vehicleWindow("v64"), nullptr);
  EXPECT_NE(s->vehicleWindow("v63"), nullptr);
  EXPECT_EQ(s->stats().fused, FusionService::kMaxVehicles + 1);
  const auto refused = std::count_if(sink_.notes.begin(), sink_.notes.end(), [](const std::string& n) {
    return n.find("more than 64 vehicles: vehicle 'v64'") != std::string::npos;
  });
  EXPECT_EQ(refused, 1);
}

TEST_F(FusionServiceTest, AWriterThatLeftKeepsItsVehicleForTheModelsStillOnTheirWay) {
  auto s = Make();
  s->onWriterUserData(kWriterA, "tessera.vehicle=a");
  s->onWriterRemoved(kWriterA);
  Accept(*s, "a1", 1);
  s->fuseBatch();
  EXPECT_NE(s->vehicleWindow("a"), nullptr);
  // A writer that announces other user data later follows no vehicle any more.
  s->onWriterUserData(kWriterB, "tessera.vehicle=b");
  s->onWriterUserData(kWriterB, "");
  Accept(*s, "b1", 1, 1.0f, kWriterB);
  s->fuseBatch();
  EXPECT_EQ(s->vehicleWindow("b"), nullptr);
}

TEST(FusionStats, JsonKeepsItsFieldNames) {
  FusionStats s;
  s.received = 3;
  s.world_update_samples = 2;
  s.sensors["a"].source_gaps = 4;
  s.sensors["a"].overflow = "newest-wins";
  const nlohmann::json j = ToJson(s);
  EXPECT_EQ(j.at("received"), 3);
  EXPECT_EQ(j.at("world_map_updates").at("samples"), 2);
  EXPECT_EQ(j.at("sensors").at("a").at("source_gaps"), 4);
  EXPECT_EQ(j.at("sensors").at("a").at("overflow"), "newest-wins");
  for (const char* k : {"fused", "cells_updated", "dropped", "rejected", "latency_ms", "latency_max_ms_per_s",
                        "chunks_resident", "chunks_evicted", "maps_published", "map_updates_published", "backend",
                        "lanes"})
    EXPECT_TRUE(j.contains(k)) << k;
}

}  // namespace
}  // namespace tessera
