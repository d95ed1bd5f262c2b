// FusionModelReader with writer bindings (dds/SensorIdentity.h) on real Fast DDS in
// one process, without DDS Security: the bindings are given by hand, as fusion's
// discovery listener would store them. A writer bound to 'b' can neither write
// models for 'a' nor end 'a''s instance (a dispose), which would mark 'a' gone.
#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <thread>
#include <vector>

#include "SensorModelPubSubTypes.h"
#include "dds/DdsContext.h"
#include "dds/FusionModelReader.h"
#include "dds/FusionWireDecoder.h"
#include "dds/FusionWriterKey.h"
#include "dds/SensorModelCodec.h"
#include "fusion/SamplingWarp.h"
#include "support/TestIds.h"
#include "tests/fusion/NoteRecordingSink.h"

namespace tessera {
namespace {

msg::SensorModel Model(const std::string& id, uint64_t seq) {
  SensorModelSample s;
  s.sensor_id = id;
  s.sequence = seq;
  s.model = PolarModel({-M_PI / 2, M_PI / 180, 180, M_PI / 180}, {0.0, 0.05, 100});
  s.model.at(0, 10) = 5.0f;
  msg::SensorModel m;
  EXPECT_TRUE(EncodeSensorModel(s, {}, m).ok());
  return m;
}

TEST(FusionModelReaderIdentity, AnotherWritersModelsAndDisposeAreRefused) {
  DdsOptions o;
  o.domain_id = ClaimTestDomain();
  auto fusion_ctx = DdsContext::Create(o), sensors_ctx = DdsContext::Create(o);
  ASSERT_TRUE(fusion_ctx.ok() && sensors_ctx.ok());
  auto type = [] { return dds::TypeSupport(new msg::SensorModelPubSubType()); };
  auto reader = (*fusion_ctx)->createReader(TopicKind::kSensorModel, type());
  auto wa = (*sensors_ctx)->createWriter(TopicKind::kSensorModel, type());
  auto wb = (*sensors_ctx)->createWriter(TopicKind::kSensorModel, type());
  ASSERT_TRUE(reader.ok() && wa.ok() && wb.ok());
  ASSERT_TRUE(WaitForMatch(*wa, 1, 10.0) && WaitForMatch(*wb, 1, 10.0));
  WriterBindings bindings;
  auto key = [](dds::DataWriter* w) { return WriterKeyOf(eprosima::fastrtps::rtps::InstanceHandle_t(w->guid())); };
  bindings.onDiscovered(key(*wa), {"tessera.sensor.a"});
  bindings.onDiscovered(key(*wb), {"tessera.sensor.b"});

  FusionServiceOptions so;
  so.fuser.cell_m = 0.5;
  ASSERT_TRUE(so.validate().ok());
  std::vector<std::unique_ptr<WarpBackend>> lanes;
  lanes.push_back(std::make_unique<SamplingWarp>());
  FusionWireDecoder decoder(FusionService::kDefaultMaxBatch);
  NoteRecordingSink sink;
  FusionService service(so, std::move(lanes), decoder, sink);
  FusionModelReader model_reader(**reader, &bindings);
  service.start(service.clock().monotonic_ns());

  msg::SensorModel honest = Model("a", 1), forged = Model("a", 2);
  ASSERT_TRUE((*wa)->write(&honest));
  ASSERT_TRUE((*wb)->write(&forged));
  ASSERT_EQ((*wb)->dispose(&forged, eprosima::fastrtps::rtps::c_InstanceHandle_Unknown), ReturnCode_t::RETCODE_OK);
  (*wb)->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  (*wa)->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (service.identityMismatches() < 2 && std::chrono::steady_clock::now() < end) {
    model_reader.drain(service);
    service.fuseBatch();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  model_reader.drain(service);
  service.fuseBatch();
  EXPECT_EQ(service.identityMismatches(), 2u) << service.lastError();  // the forged model and the dispose
  const FusionStats st = service.stats();
  ASSERT_EQ(st.sensors.count("a"), 1u);
  EXPECT_EQ(st.sensors.at("a").received, 1u);
  EXPECT_EQ(st.sensors.at("a").fused, 1u);
  EXPECT_EQ(st.rejected, 2u);
  service.publishStatus(service.clock().monotonic_ns());
  ASSERT_EQ(sink.status.size(), 1u);
  ASSERT_EQ(sink.status[0].sensors.size(), 1u);
  EXPECT_FALSE(sink.status[0].sensors[0].stale) << "b's dispose marked a gone";
  EXPECT_NE(service.lastError().find("bound to sensor id 'b'"), std::string::npos) << service.lastError();
}

}  // namespace
}  // namespace tessera
