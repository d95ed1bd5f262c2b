// tessera/source_status on real Fast DDS in one process: a sensor process's counters
// (dds/SourceStatusPublisher.h) reach a fusion node's tessera/sensor_status for a
// sensor that never sent a model, and fusion's discovery listener binds a
// source-status writer to the sensor id its partition names, so a sample for another
// id is refused and counted as an identity mismatch (as DDS Security's partitions do,
// dds/SensorIdentity.h; here without security, the partitions given by hand).
#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <thread>
#include <vector>

#include "SourceStatusPubSubTypes.h"
#include "StatusPubSubTypes.h"
#include "dds/DdsContext.h"
#include "dds/FusionNode.h"
#include "dds/FusionSourceStatusReader.h"
#include "dds/FusionWireDecoder.h"
#include "dds/SourceStatusPublisher.h"
#include "dds/WriterIdentityListener.h"
#include "fusion/SamplingWarp.h"
#include "support/TestIds.h"
#include "support/WaitUntil.h"
#include "tests/fusion/NoteRecordingSink.h"

namespace tessera {
namespace {

msg::SourceStat Counts(uint64_t received, uint64_t no_transform) {
  msg::SourceStat s;
  s.readings_received(received);
  s.readings_published(0);
  s.no_transform(no_transform);
  s.tilted(1);
  s.late(2);
  s.transform_seen(true);
  s.newest_transform_age_s(0.75);
  return s;
}

std::vector<std::unique_ptr<WarpBackend>> OneLane() {
  std::vector<std::unique_ptr<WarpBackend>> lanes;
  lanes.push_back(std::make_unique<SamplingWarp>());
  return lanes;
}

TEST(SourceStatus, ASensorsCountersReachFusionsSensorStatusWithoutAnyModel) {
  const int domain = ClaimTestDomain();
  FusionNodeOptions fo;
  fo.dds.domain_id = domain;
  FusionServiceOptions so;
  so.fuser.cell_m = 0.5;
  so.status_hz = 10.0;
  ASSERT_TRUE(so.validate().ok());
  auto node = FusionNode::Create(fo, so, OneLane());
  ASSERT_TRUE(node.ok()) << node.error().ToString();
  std::atomic<bool> stop{false};
  std::thread loop([&] { (*node)->run([&] { return stop.load(); }); });

  DdsOptions o;
  o.domain_id = domain;
  auto sensor_ctx = DdsContext::Create(o), watcher_ctx = DdsContext::Create(o);
  ASSERT_TRUE(sensor_ctx.ok() && watcher_ctx.ok());
  auto watcher = (*watcher_ctx)->createReader(TopicKind::kSensorStatus,
                                              dds::TypeSupport(new msg::SensorStatusPubSubType()));
  ASSERT_TRUE(watcher.ok());
  auto publisher = SourceStatusPublisher::Create(**sensor_ctx, {"front", "ros2", "tf", 1.0});
  ASSERT_TRUE(publisher.ok()) << publisher.error().ToString();
  (*publisher)->publishIfDue(Counts(5, 5));
  (*publisher)->publishIfDue(Counts(6, 6));  // within the period: not written
  (*publisher)->publish(Counts(40, 37), SourceState::kFinished);  // the final counts and how the run ended: now

  msg::SensorStatus got;
  bool arrived = WaitUntil(15.0, [&] {
    msg::SensorStatus m;
    dds::SampleInfo info;
    while (TakeNext(*watcher, m, info) == TakeResult::kSample)
      if (m.sensor_id().to_string() == "front" && m.stat().source_reported()) got = m;
    return got.stat().source().readings_received() == 40;
  });
  stop = true;
  (*node)->requestStop();
  loop.join();
  ASSERT_TRUE(arrived) << "no tessera/sensor_status with the final source counts";
  const msg::SensorStat& s = got.stat();
  EXPECT_EQ(s.samples_fused(), 0u);
  EXPECT_EQ(s.source_kind().to_string(), "ros2");
  EXPECT_EQ(s.pose_source().to_string(), "tf");
  EXPECT_EQ(s.source_state().to_string(), "finished");
  EXPECT_GT(s.source_received_ns(), 0);
  EXPECT_EQ(s.source().no_transform(), 37u);
  EXPECT_EQ(s.source().tilted(), 1u);
  EXPECT_EQ(s.source().late(), 2u);
  EXPECT_TRUE(s.source().transform_seen());
  EXPECT_DOUBLE_EQ(s.source().newest_transform_age_s(), 0.75);
  EXPECT_EQ((*node)->service().stats().source_status_rejected, 0u);
}

TEST(SourceStatus, AWriterBoundToAnotherSensorIsRefusedAsAnIdentityMismatch) {
  DdsOptions o;
  o.domain_id = ClaimTestDomain();
  WriterBindings bindings;
  WriterIdentityListener listener(bindings);
  auto fusion_ctx = DdsContext::Create(o, &listener), sensor_ctx = DdsContext::Create(o);
  ASSERT_TRUE(fusion_ctx.ok() && sensor_ctx.ok());
  auto type = [] { return dds::TypeSupport(new msg::SourceStatusPubSubType()); };
  auto reader = (*fusion_ctx)->createReader(TopicKind::kSourceStatus, type(), kAnySensorPartition);
  // The writer of sensor 'b' (its partition names 'b'), writing for 'a' and for 'b'.
  auto writer = (*sensor_ctx)->createWriter(TopicKind::kSourceStatus, type(), "tessera.sensor.b");
  ASSERT_TRUE(reader.ok() && writer.ok());
  ASSERT_TRUE(WaitForMatch(*writer, 1, 10.0));
  // Fusion binds the writer when discovery announces it (not necessarily before it matches).
  ASSERT_TRUE(WaitUntil(10.0, [&] { return bindings.size() >= 1; })) << "the writer was never bound";

  FusionServiceOptions so;
  so.fuser.cell_m = 0.5;
  ASSERT_TRUE(so.validate().ok());
  FusionWireDecoder decoder(FusionService::kDefaultMaxBatch);
  NoteRecordingSink sink;
  FusionService service(so, OneLane(), decoder, sink);
  FusionSourceStatusReader source_reader(**reader, &bindings);

  msg::SourceStatus forged, honest;
  forged.sensor_id("a");
  forged.stat(Counts(9, 9));
  honest.sensor_id("b");
  honest.stat(Counts(3, 1));
  ASSERT_TRUE((*writer)->write(&forged));
  ASSERT_TRUE((*writer)->write(&honest));
  (*writer)->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  ASSERT_TRUE(WaitUntil(10.0, [&] {
    source_reader.drain(service);
    return service.stats().source_status_received + service.identityMismatches() >= 2;
  }));
  EXPECT_EQ(service.identityMismatches(), 1u) << service.lastError();
  EXPECT_NE(service.lastError().find("source status sample for sensor id 'a'"), std::string::npos)
      << service.lastError();
  service.publishStatus(0);
  ASSERT_EQ(sink.status.size(), 1u);
  ASSERT_EQ(sink.status[0].sensors.size(), 1u);
  EXPECT_EQ(sink.status[0].sensors[0].sensor_id, "b");
  EXPECT_EQ(sink.status[0].sensors[0].source.stat.readings_received, 3u);
}

}  // namespace
}  // namespace tessera
