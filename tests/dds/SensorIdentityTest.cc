// The binding of sensor ids to DDS writers under DDS Security (dds/SensorIdentity.h),
// without DDS: which partition a sensor writes in, which id a writer's partitions
// bind it to, and the verdict on each sample.
#include "dds/SensorIdentity.h"

#include <gtest/gtest.h>

#include <thread>

namespace tessera {
namespace {

WriterBindings::Key KeyOf(uint8_t n) {
  WriterBindings::Key k{};
  k[15] = n;
  return k;
}

TEST(SensorIdentity, PartitionNamesTheSensorId) {
  auto p = SensorPartition("lms-front");
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(*p, "tessera.sensor.lms-front");
  EXPECT_EQ(BoundSensorId({*p}), std::optional<std::string>("lms-front"));
}

TEST(SensorIdentity, IdsThatWouldBePatternsHaveNoPartition) {
  EXPECT_FALSE(SensorPartition("").ok());
  for (const char* id : {"*", "sensor-*", "a?", "[ab]", "a\\b", "x]"}) {
    const auto p = SensorPartition(id);
    ASSERT_FALSE(p.ok()) << id;
    EXPECT_NE(p.error().message.find("may not hold"), std::string::npos) << p.error().message;
  }
}

TEST(SensorIdentity, OnlyOneSensorPartitionBindsAnId) {
  EXPECT_EQ(BoundSensorId({}), std::nullopt);                                  // the default partition
  EXPECT_EQ(BoundSensorId({""}), std::nullopt);
  EXPECT_EQ(BoundSensorId({"tessera.sensor."}), std::nullopt);                 // no id
  EXPECT_EQ(BoundSensorId({"tessera.sensor.*"}), std::nullopt);                // every sensor
  EXPECT_EQ(BoundSensorId({"tessera.sensor.a*"}), std::nullopt);
  EXPECT_EQ(BoundSensorId({"other.a"}), std::nullopt);                         // another prefix
  EXPECT_EQ(BoundSensorId({"Tessera.sensor.a"}), std::nullopt);
  EXPECT_EQ(BoundSensorId({"tessera.sensor.a", "tessera.sensor.b"}), std::nullopt);  // which one?
  EXPECT_EQ(BoundSensorId({"tessera.sensor.a", ""}), std::nullopt);
  EXPECT_EQ(BoundSensorId({"tessera.sensor.a.b"}), std::optional<std::string>("a.b"));
}

TEST(SensorIdentity, SampleMustCarryItsWritersBoundId) {
  WriterBindings b;
  b.onDiscovered(KeyOf(1), {"tessera.sensor.sensor-a"});
  b.onDiscovered(KeyOf(2), {"tessera.sensor.sensor2-b"});
  b.onDiscovered(KeyOf(3), {});
  EXPECT_EQ(b.check(KeyOf(1), "sensor-a").check, IdentityCheck::kMatch);
  EXPECT_EQ(b.check(KeyOf(2), "sensor2-b").check, IdentityCheck::kMatch);
  const IdentityVerdict forged = b.check(KeyOf(2), "sensor-a");
  EXPECT_EQ(forged.check, IdentityCheck::kMismatch);
  EXPECT_EQ(forged.bound_id, "sensor2-b");
  EXPECT_EQ(DescribeRefusal(forged, "sensor-a"),
            "sensor model sample for sensor id 'sensor-a' from a writer bound to sensor id 'sensor2-b' (DDS "
            "Security partition tessera.sensor.sensor2-b): identity mismatch, refused");
  EXPECT_EQ(b.check(KeyOf(3), "sensor-a").check, IdentityCheck::kUnbound);
  EXPECT_EQ(b.check(KeyOf(4), "sensor-a").check, IdentityCheck::kUnknownWriter);
  EXPECT_EQ(DescribeRefusal(b.check(KeyOf(1), "sensor-a"), "sensor-a"), "");
  EXPECT_NE(DescribeRefusal(b.check(KeyOf(4), "x"), "x").find("no discovery data"), std::string::npos);
}

TEST(SensorIdentity, PartitionChangedAfterMatchingUnbindsForGood) {
  WriterBindings b;
  b.onDiscovered(KeyOf(1), {"tessera.sensor.sensor2-b"});
  b.onQosChanged(KeyOf(1), {"tessera.sensor.sensor2-b"});  // announced again, same partition
  EXPECT_EQ(b.check(KeyOf(1), "sensor2-b").check, IdentityCheck::kMatch);
  b.onQosChanged(KeyOf(1), {"tessera.sensor.sensor-a"});  // moves into another sensor's id
  EXPECT_EQ(b.check(KeyOf(1), "sensor-a").check, IdentityCheck::kUnbound);
  EXPECT_EQ(b.check(KeyOf(1), "sensor2-b").check, IdentityCheck::kUnbound);
  b.onQosChanged(KeyOf(1), {"tessera.sensor.sensor2-b"});  // and back: still unbound
  EXPECT_EQ(b.check(KeyOf(1), "sensor2-b").check, IdentityCheck::kUnbound);
  b.onQosChanged(KeyOf(2), {"tessera.sensor.sensor-a"});  // a change for a writer never discovered
  EXPECT_EQ(b.check(KeyOf(2), "sensor-a").check, IdentityCheck::kUnbound);
}

TEST(SensorIdentity, RemovedWritersAreKeptBoundedly) {
  WriterBindings b;
  b.onDiscovered(KeyOf(1), {"tessera.sensor.a"});
  b.onRemoved(KeyOf(1));
  // Its last samples may still be in the reader: they keep their binding.
  EXPECT_EQ(b.check(KeyOf(1), "a").check, IdentityCheck::kMatch);
  b.onRemoved(KeyOf(9));  // never discovered: nothing kept
  EXPECT_EQ(b.size(), 1u);
  for (size_t i = 0; i < WriterBindings::kRemovedKept; ++i) {
    WriterBindings::Key k{};
    k[0] = static_cast<uint8_t>(1 + (i >> 8));
    k[1] = static_cast<uint8_t>(i & 0xff);
    b.onDiscovered(k, {"tessera.sensor.x"});
    b.onRemoved(k);
  }
  EXPECT_EQ(b.size(), WriterBindings::kRemovedKept);
  EXPECT_EQ(b.check(KeyOf(1), "a").check, IdentityCheck::kUnknownWriter);  // the oldest went first
}

TEST(SensorIdentity, DiscoveryAndChecksFromTwoThreads) {
  WriterBindings b;
  b.onDiscovered(KeyOf(0), {"tessera.sensor.a"});
  std::thread discovery([&] {
    for (int i = 1; i < 2000; ++i) {
      WriterBindings::Key k{};
      k[0] = static_cast<uint8_t>(i >> 8);
      k[1] = static_cast<uint8_t>(i & 0xff);
      k[2] = 1;
      b.onDiscovered(k, {"tessera.sensor.b"});
      b.onRemoved(k);
    }
  });
  for (int i = 0; i < 2000; ++i) ASSERT_EQ(b.check(KeyOf(0), "a").check, IdentityCheck::kMatch);
  discovery.join();
}

}  // namespace
}  // namespace tessera
