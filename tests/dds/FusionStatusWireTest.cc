// tessera/fusion_status on the wire (idl/Status.idl): the shard fields come through
// the generated type's CDR, and they are the sample's tail, so what the IDL says of
// mixed versions holds: a sample without them (an older fusion's) is not taken for
// a new one with zeros, it fails to deserialize (the gateway counts it malformed).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "StatusPubSubTypes.h"

namespace tessera {
namespace {

msg::FusionStatus ShardStatus() {
  msg::FusionStatus s;
  s.fusion_id("fusion-1-of-3");
  s.session_id(0x1234);
  s.samples_fused(40);
  s.histogram_bounds_ms({1.0, 2.0});
  s.warp_count(9);
  s.shard_index(1);
  s.shard_count(3);
  s.samples_foreign(17);
  return s;
}

std::vector<uint8_t> Serialize(msg::FusionStatus s) {
  msg::FusionStatusPubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&s)());
  EXPECT_TRUE(type.serialize(&s, &payload));
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

bool Deserialize(const std::vector<uint8_t>& bytes, msg::FusionStatus& out) {
  msg::FusionStatusPubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes.size()));
  std::copy(bytes.begin(), bytes.end(), payload.data);
  payload.length = static_cast<uint32_t>(bytes.size());
  return type.deserialize(&payload, &out);
}

TEST(FusionStatusWire, TheShardFieldsComeThrough) {
  msg::FusionStatus got;
  ASSERT_TRUE(Deserialize(Serialize(ShardStatus()), got));
  EXPECT_EQ(got.shard_index(), 1);
  EXPECT_EQ(got.shard_count(), 3);
  EXPECT_EQ(got.samples_foreign(), 17u);
  EXPECT_EQ(got.warp_count(), 9u);
  EXPECT_EQ(got.fusion_id().to_string(), "fusion-1-of-3");
}

TEST(FusionStatusWire, AnOlderFusionsSampleWithoutTheShardTailDoesNotDeserialize) {
  // The tail: two longs and an unsigned long long after warp_count (8-aligned), 16 bytes.
  std::vector<uint8_t> bytes = Serialize(ShardStatus());
  ASSERT_GT(bytes.size(), 16u);
  bytes.resize(bytes.size() - 16);
  msg::FusionStatus got;
  EXPECT_FALSE(Deserialize(bytes, got));
}

}  // namespace
}  // namespace tessera
