#include "dds/KeyGuardedType.h"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include "SensorModelPubSubTypes.h"

namespace tessera {
namespace {

using Handle = eprosima::fastrtps::rtps::InstanceHandle_t;

Handle KeyOf(eprosima::fastdds::dds::TopicDataType& type, const std::string& sensor_id) {
  msg::SensorModel m;
  m.sensor_id(sensor_id);
  Handle h;
  EXPECT_TRUE(type.getKey(&m, &h, false));
  return h;
}

// Four threads take the keys of their own sensors through one shared type object,
// as a participant's DataWriters do, and every handle must be the one the same key
// gets alone. The unguarded generated type shares its key buffer and MD5 state
// between the threads (KeyGuardedType.h); under TSan (tests/sanitizers) this test
// would report that race if the lock were missing, and without TSan a wrong
// handle shows as a mismatch whenever two threads interleave.
TEST(KeyGuardedType, ConcurrentGetKeyGivesEachSampleItsOwnHandle) {
  constexpr int kThreads = 4, kSensorsPerThread = 8, kRounds = 2000;
  msg::SensorModelPubSubType reference;
  std::vector<std::string> ids;
  std::vector<Handle> expected;
  for (int i = 0; i < kThreads * kSensorsPerThread; ++i) {
    ids.push_back("sensor-" + std::to_string(i) + std::string(static_cast<size_t>(i % 5) * 7, 'x'));
    expected.push_back(KeyOf(reference, ids.back()));
  }
  ASSERT_NE(expected[0], expected[1]);  // distinct keys, distinct handles (MD5: the key exceeds 16 bytes)

  KeyGuardedType<msg::SensorModelPubSubType> shared;
  std::atomic<int> wrong{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      msg::SensorModel m;
      for (int r = 0; r < kRounds; ++r) {
        const int i = t * kSensorsPerThread + r % kSensorsPerThread;
        m.sensor_id(ids[static_cast<size_t>(i)]);
        Handle h;
        if (!shared.getKey(&m, &h, false) || h != expected[static_cast<size_t>(i)]) ++wrong;
      }
    });
  for (auto& th : threads) th.join();
  EXPECT_EQ(wrong.load(), 0) << "of " << kThreads * kRounds << " keys";
}

}  // namespace
}  // namespace tessera
