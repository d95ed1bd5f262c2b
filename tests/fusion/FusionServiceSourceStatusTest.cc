// FusionService::onSourceStatus: a sensor process's tessera/source_status reaches
// fusion's per-sensor report (tessera/fusion_status and tessera/sensor_status) even
// when none of its readings became a model; the newest one wins; bad ones are refused
// and counted; and the sensors kept are bounded whatever ids arrive.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "fusion/FusionService.h"
#include "fusion/SamplingWarp.h"
#include "tests/fusion/NoteRecordingSink.h"
#include "support/FusionTestModels.h"

namespace tessera {
namespace {

using testing_models::NoDecoder;

using ReportSink = NoteRecordingSink;  // keeps the fusion and sensor status reports and the log lines

struct Fixture {
  NoDecoder decoder;
  ReportSink sink;
  std::unique_ptr<FusionService> service;
  Fixture() {
    FusionServiceOptions o;
    o.fuser.cell_m = 0.5;
    EXPECT_TRUE(o.validate().ok());
    std::vector<std::unique_ptr<WarpBackend>> lanes;
    lanes.push_back(std::make_unique<SamplingWarp>());
    service = std::make_unique<FusionService>(o, std::move(lanes), decoder, sink);
  }
};

SourceStatusReport Laser(uint64_t received, uint64_t no_transform, int64_t received_ns = 1) {
  SourceStatusReport r;
  r.source = "ros2";
  r.pose_source = "tf";
  r.stamp_ns = 1'700'000'000'000'000'000;
  r.received_ns = received_ns;
  r.stat.readings_received = received;
  r.stat.readings_published = 0;
  r.stat.readings_rejected = 1;
  r.stat.no_transform = no_transform;
  r.stat.tilted = 2;
  r.stat.late = 3;
  r.stat.no_camera_info = 0;
  r.stat.transform_seen = true;
  r.stat.newest_transform_age_s = 0.25;
  return r;
}

TEST(FusionServiceSourceStatus, ASensorWithNoFusedModelIsReportedWithItsCounters) {
  Fixture f;
  f.service->onSourceStatus("front", Laser(40, 37));
  f.service->publishStatus(0);
  ASSERT_EQ(f.sink.status.size(), 1u);
  ASSERT_EQ(f.sink.status[0].sensors.size(), 1u);
  const SensorStatReport& s = f.sink.status[0].sensors[0];
  EXPECT_EQ(s.sensor_id, "front");
  EXPECT_EQ(s.samples_fused, 0u);
  EXPECT_EQ(s.samples_received, 0u);
  EXPECT_TRUE(s.stale);  // no model arrives: silent, as fusion/SensorHealth.h says
  ASSERT_TRUE(s.source_reported);
  EXPECT_EQ(s.source.source, "ros2");
  EXPECT_EQ(s.source.pose_source, "tf");
  EXPECT_EQ(s.source.received_ns, 1);
  EXPECT_EQ(s.source.stat.readings_received, 40u);
  EXPECT_EQ(s.source.stat.readings_published, 0u);
  EXPECT_EQ(s.source.stat.readings_rejected, 1u);
  EXPECT_EQ(s.source.stat.no_transform, 37u);
  EXPECT_EQ(s.source.stat.tilted, 2u);
  EXPECT_EQ(s.source.stat.late, 3u);
  EXPECT_TRUE(s.source.stat.transform_seen);
  EXPECT_DOUBLE_EQ(s.source.stat.newest_transform_age_s, 0.25);
  // tessera/sensor_status carries the same.
  ASSERT_EQ(f.sink.sensor.size(), 1u);
  EXPECT_EQ(f.sink.sensor[0].sensor_id, "front");
  EXPECT_EQ(f.sink.sensor[0].source.stat.no_transform, 37u);
  // The stats file counts it, and no model record was made for it.
  const FusionStats st = f.service->stats();
  EXPECT_EQ(st.source_status_received, 1u);
  EXPECT_TRUE(st.sensors.empty());
  EXPECT_EQ(st.received, 0u);
}

TEST(FusionServiceSourceStatus, TheNewestStatusOfEachSensorIsKept) {
  Fixture f;
  f.service->onSourceStatus("front", Laser(10, 1, 1));
  f.service->onSourceStatus("rear", Laser(5, 0, 2));
  f.service->onSourceStatus("front", Laser(20, 4, 3));
  f.service->publishStatus(0);
  ASSERT_EQ(f.sink.status.size(), 1u);
  const auto& sensors = f.sink.status[0].sensors;
  ASSERT_EQ(sensors.size(), 2u);
  EXPECT_EQ(sensors[0].sensor_id, "front");
  EXPECT_EQ(sensors[0].source.stat.readings_received, 20u);
  EXPECT_EQ(sensors[0].source.stat.no_transform, 4u);
  EXPECT_EQ(sensors[1].sensor_id, "rear");
  EXPECT_EQ(sensors[1].source.stat.readings_received, 5u);
}

TEST(FusionServiceSourceStatus, AnEmptyIdAnIdNotUtf8OrABadTransformAgeIsRefusedAndCounted) {
  Fixture f;
  SourceStatusReport nan_age = Laser(1, 0), negative_age = Laser(1, 0), infinite_age = Laser(1, 0);
  nan_age.stat.newest_transform_age_s = std::numeric_limits<double>::quiet_NaN();
  negative_age.stat.newest_transform_age_s = -1.0;
  infinite_age.stat.newest_transform_age_s = std::numeric_limits<double>::infinity();
  f.service->onSourceStatus("", Laser(1, 0));
  f.service->onSourceStatus(std::string(kMaxSensorIdChars + 1, 'x'), Laser(1, 0));
  f.service->onSourceStatus("a", nan_age);
  f.service->onSourceStatus("b", negative_age);
  f.service->onSourceStatus("c", infinite_age);
  EXPECT_NE(f.service->lastError().find("newest_transform_age_s"), std::string::npos) << f.service->lastError();
  f.service->onSourceStatus("d\xff", Laser(1, 0));
  EXPECT_NE(f.service->lastError().find("is not UTF-8"), std::string::npos) << f.service->lastError();
  const FusionStats st = f.service->stats();
  EXPECT_EQ(st.source_status_received, 6u);
  EXPECT_EQ(st.source_status_rejected, 6u);
  ASSERT_EQ(f.sink.notes.size(), 1u);  // the first refusal; the counter has them all
  EXPECT_EQ(ToJson(st).at("source_status").at("rejected"), 6);
  f.service->publishStatus(0);
  EXPECT_TRUE(f.sink.status[0].sensors.empty());
}

TEST(FusionServiceSourceStatus, AFloodOfIdsKeepsAtMostTheBound) {
  Fixture f;
  const size_t extra = 10;
  for (size_t i = 0; i < FusionService::kMaxSourceSensors + extra; ++i)
    f.service->onSourceStatus("s" + std::to_string(i), Laser(i, 0, static_cast<int64_t>(i + 1)));
  // A sensor heard again is not new: it replaces its own entry.
  f.service->onSourceStatus("s" + std::to_string(FusionService::kMaxSourceSensors), Laser(7, 0, 1'000'000));
  const FusionStats st = f.service->stats();
  EXPECT_EQ(st.source_status_evicted, extra);
  f.service->publishStatus(0);
  const auto& sensors = f.sink.status[0].sensors;
  ASSERT_EQ(sensors.size(), FusionService::kMaxSourceSensors);
  for (const SensorStatReport& s : sensors)
    for (size_t i = 0; i < extra; ++i) EXPECT_NE(s.sensor_id, "s" + std::to_string(i)) << "the oldest are forgotten";
}

}  // namespace
}  // namespace tessera
