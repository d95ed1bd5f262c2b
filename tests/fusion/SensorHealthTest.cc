#include "fusion/SensorHealth.h"

#include <gtest/gtest.h>

namespace tessera {
namespace {

constexpr int64_t kMs = 1000000;
WriterKey W(uint8_t n) {
  WriterKey k{};
  k[15] = n;
  return k;
}

TEST(SensorHealth, LivelinessLostMakesASensorStaleAndANewWriterRevivesIt) {
  SensorHealth h;
  for (int i = 0; i < 10; ++i) h.onSample("a", W(1), i * 100 * kMs);
  EXPECT_FALSE(h.stale("a", 950 * kMs));
  h.onLiveliness(W(1), false);  // SIGKILL: the lease expired
  EXPECT_EQ(h.staleReason("a", 960 * kMs), StaleReason::kLivelinessLost);
  h.onLiveliness(W(2), true);  // the restarted process's writer, before its first sample
  EXPECT_TRUE(h.stale("a", 970 * kMs));
  h.onSample("a", W(2), 980 * kMs);
  EXPECT_FALSE(h.stale("a", 990 * kMs));
  EXPECT_TRUE(h.alive("a"));
}

TEST(SensorHealth, ASilentSensorIsStaleAfterTheSilenceLimit) {
  SensorHealth h;  // 1 s, or 3 mean intervals
  for (int i = 0; i < 10; ++i) h.onSample("a", W(1), i * 100 * kMs);
  EXPECT_FALSE(h.stale("a", (900 + 999) * kMs));
  EXPECT_EQ(h.staleReason("a", (900 + 1001) * kMs), StaleReason::kSilent);
}

TEST(SensorHealth, SlowSensorsGetThreeIntervals) {
  SensorHealth h;
  for (int i = 0; i < 5; ++i) h.onSample("slow", W(1), i * 1000 * kMs);  // 1 Hz
  EXPECT_FALSE(h.stale("slow", (4000 + 2900) * kMs));
  EXPECT_TRUE(h.stale("slow", (4000 + 3100) * kMs));
}

TEST(SensorHealth, ASensorWithSamplesWaitingIsNotSilent) {
  SensorHealth h;
  h.onSample("replay", W(1), 0);
  h.onBacklog("replay", 1500 * kMs);  // throttled by back-pressure, its queue full
  EXPECT_FALSE(h.stale("replay", 2000 * kMs));
  EXPECT_TRUE(h.stale("replay", 2600 * kMs));
}

TEST(SensorHealth, AnInstanceWithNoWritersIsStale) {
  SensorHealth h;
  h.onSample("a", W(1), 0);
  h.onInstanceNotAlive("a");
  EXPECT_EQ(h.staleReason("a", 10 * kMs), StaleReason::kLivelinessLost);
  EXPECT_TRUE(h.stale("never-seen", 0));
}

// A writer that lost its liveliness and regained it (blocked, then writing again):
// the listener's "regained" can be handled before the instance's NOT_ALIVE state,
// which reaches fusion with the samples. Its next sample makes it live again.
TEST(SensorHealth, AWriterThatRegainedLivelinessIsLiveAtItsNextSampleWhateverTheOrder) {
  SensorHealth h;
  for (int i = 0; i < 10; ++i) h.onSample("a", W(1), i * 100 * kMs);
  h.onLiveliness(W(1), false);
  h.onLiveliness(W(1), true);
  h.onInstanceNotAlive("a");  // taken after the listener's events
  EXPECT_EQ(h.staleReason("a", 1000 * kMs), StaleReason::kLivelinessLost);
  h.onSample("a", W(1), 1100 * kMs);
  EXPECT_EQ(h.staleReason("a", 1150 * kMs), StaleReason::kNone);
  EXPECT_TRUE(h.alive("a"));
}

// A killed process: its writer's lease expired (the listener), then fusion takes
// the samples that were still queued and the instance's NOT_ALIVE state. Those
// samples were received before the loss and do not revive the writer.
TEST(SensorHealth, QueuedSamplesTakenAfterTheLivelinessLossDoNotReviveTheWriter) {
  SensorHealth h;
  h.onSample("a", W(1), 0);
  h.onLiveliness(W(1), false);
  h.onSample("a", W(1), 10 * kMs);
  h.onSample("a", W(1), 20 * kMs);
  EXPECT_EQ(h.staleReason("a", 30 * kMs), StaleReason::kLivelinessLost);
  h.onInstanceNotAlive("a");
  EXPECT_EQ(h.staleReason("a", 40 * kMs), StaleReason::kLivelinessLost);
}

}  // namespace
}  // namespace tessera
