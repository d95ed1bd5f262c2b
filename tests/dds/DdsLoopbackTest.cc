// Real Fast DDS between two participants in one process, on loopback UDP: the
// QoS and codecs as the processes use them.
#include <gtest/gtest.h>
#include <unistd.h>

#include "SensorModelPubSubTypes.h"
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

}  // namespace
}  // namespace tessera
