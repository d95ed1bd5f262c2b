// Real Fast DDS between two participants in one process, on loopback UDP: the
// QoS and codecs as the processes use them.
#include <gtest/gtest.h>
#include <unistd.h>

#include <string>
#include <vector>

#include "GridPubSubTypes.h"
#include "SensorModelPubSubTypes.h"
#include "core/WorldGrid.h"
#include "dds/DdsContext.h"
#include "dds/SensorModelCodec.h"
#include "support/TestIds.h"

namespace tessera {
namespace {

int TestDomain() {
  static const int domain = ClaimTestDomain();  // apart from demos on domain 0 and other tests
  return domain;
}

TEST(DdsLoopback, SensorModelArrivesIntact) {
  DdsOptions o;
  o.domain_id = TestDomain();
  auto pub_ctx = DdsContext::Create(o);
  auto sub_ctx = DdsContext::Create(o);
  ASSERT_TRUE(pub_ctx.ok() && sub_ctx.ok());
  auto reader = (*sub_ctx)->createReader(TopicKind::kSensorModel, dds::TypeSupport(new msg::SensorModelPubSubType()));
  auto writer = (*pub_ctx)->createWriter(TopicKind::kSensorModel, dds::TypeSupport(new msg::SensorModelPubSubType()));
  ASSERT_TRUE(reader.ok() && writer.ok());
  ASSERT_TRUE(WaitForMatch(*writer, 1, 10.0)) << "no match on domain " << o.domain_id;

  SensorModelSample s;
  s.sensor_id = "loopback";
  s.sequence = 7;
  s.model = PolarModel({-M_PI / 2, M_PI / 360, 361, M_PI / 360}, {0.0, 0.05, 1639});
  for (int b = 0; b < 361; ++b) {
    for (int i = 0; i < 100 + b; ++i) s.model.at(b, i) = -3.0f;
    s.model.at(b, 100 + b) = 9.0f;
  }
  msg::SensorModel m;
  ASSERT_TRUE(EncodeSensorModel(s, {}, m).ok());
  ASSERT_TRUE((*writer)->write(&m));

  dds::WaitSet ws;
  (*reader)->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
  ws.attach_condition((*reader)->get_statuscondition());
  dds::ConditionSeq active;
  ASSERT_EQ(ws.wait(active, eprosima::fastrtps::Duration_t(10, 0)), ReturnCode_t::RETCODE_OK);
  msg::SensorModel got;
  dds::SampleInfo info;
  ASSERT_EQ((*reader)->take_next_sample(&got, &info), ReturnCode_t::RETCODE_OK);
  auto d = DecodeSensorModel(got);
  ASSERT_TRUE(d.ok()) << d.error().ToString();
  EXPECT_EQ(d->sequence, 7u);
  EXPECT_FLOAT_EQ(d->model.at(360, 460), 9.0f);
  EXPECT_FLOAT_EQ(d->model.at(360, 459), -3.0f);
  EXPECT_EQ(d->model.extent(360), 461);
}

// A sample without data between two samples does not end a TakeNext loop: what
// comes after it is read in the same loop. Here on tessera/grid, where fusion
// unregisters (and so disposes) the chunks it evicts.
TEST(DdsLoopback, TakeNextReadsPastASampleWithoutData) {
  DdsOptions o;
  o.domain_id = TestDomain();
  auto pub_ctx = DdsContext::Create(o);
  auto sub_ctx = DdsContext::Create(o);
  ASSERT_TRUE(pub_ctx.ok() && sub_ctx.ok());
  auto reader = (*sub_ctx)->createReader(TopicKind::kGrid, dds::TypeSupport(new msg::GridChunkPubSubType()));
  auto writer = (*pub_ctx)->createWriter(TopicKind::kGrid, dds::TypeSupport(new msg::GridChunkPubSubType()));
  ASSERT_TRUE(reader.ok() && writer.ok());
  ASSERT_TRUE(WaitForMatch(*writer, 1, 10.0)) << "no match on domain " << o.domain_id;
  auto chunk = [](int32_t cx) {
    msg::GridChunk c;
    c.cx(cx);
    c.cy(0);
    c.cell_m(0.05);
    c.chunk_cells(WorldGrid::kChunkCells);
    c.revision(1);
    c.log_odds(std::vector<float>(WorldGrid::kChunkCells * WorldGrid::kChunkCells, 1.0f));
    return c;
  };
  msg::GridChunk a = chunk(1), b = chunk(2);
  ASSERT_TRUE((*writer)->write(&a));
  ASSERT_EQ((*writer)->unregister_instance(&a, eprosima::fastrtps::rtps::c_InstanceHandle_Unknown),
            ReturnCode_t::RETCODE_OK);  // disposes too (autodispose): a sample without data
  ASSERT_TRUE((*writer)->write(&b));
  ASSERT_EQ((*writer)->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)), ReturnCode_t::RETCODE_OK);
  std::vector<int32_t> got;
  msg::GridChunk m;
  dds::SampleInfo info;
  for (TakeResult t; (t = TakeNext(*reader, m, info)) != TakeResult::kNone;) {
    ASSERT_EQ(t, TakeResult::kSample);
    got.push_back(m.cx());
  }
  // Chunk 1's data was replaced by its disposal (keep last 1 per instance), which
  // comes first: a loop that ended at it read nothing.
  EXPECT_EQ(got, (std::vector<int32_t>{2}));
}

}  // namespace
}  // namespace tessera
