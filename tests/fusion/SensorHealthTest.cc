#include "fusion/SensorHealth.h"

#include <gtest/gtest.h>

namespace tessera {
namespace {

constexpr int64_t kNsPerMs = 1000000;
WriterKey W(uint8_t n) {
  WriterKey k{};
  k[15] = n;
  return k;
}

TEST(SensorHealth, LivelinessLostMakesASensorStaleAndANewWriterRevivesIt) {
  SensorHealth h;
  for (int i = 0; i < 10; ++i) h.onSample("a", W(1), i * 100 * kNsPerMs);
  EXPECT_FALSE(h.stale("a", 950 * kNsPerMs));
  h.onLiveliness(W(1), false);  // SIGKILL: the lease expired
  EXPECT_EQ(h.staleReason("a", 960 * kNsPerMs), StaleReason::kLivelinessLost);
  h.onLiveliness(W(2), true);  // the restarted process's writer, before its first sample
  EXPECT_TRUE(h.stale("a", 970 * kNsPerMs));
  h.onSample("a", W(2), 980 * kNsPerMs);
  EXPECT_FALSE(h.stale("a", 990 * kNsPerMs));
  EXPECT_TRUE(h.alive("a"));
}

TEST(SensorHealth, ASilentSensorIsStaleAfterTheSilenceLimit) {
  SensorHealth h;  // 1 s, or 3 mean intervals
  for (int i = 0; i < 10; ++i) h.onSample("a", W(1), i * 100 * kNsPerMs);
  EXPECT_FALSE(h.stale("a", (900 + 999) * kNsPerMs));
  EXPECT_EQ(h.staleReason("a", (900 + 1001) * kNsPerMs), StaleReason::kSilent);
}

TEST(SensorHealth, SlowSensorsGetThreeIntervals) {
  SensorHealth h;
  for (int i = 0; i < 5; ++i) h.onSample("slow", W(1), i * 1000 * kNsPerMs);  // 1 Hz
  EXPECT_FALSE(h.stale("slow", (4000 + 2900) * kNsPerMs));
  EXPECT_TRUE(h.stale("slow", (4000 + 3100) * kNsPerMs));
}

TEST(SensorHealth, ASensorWithSamplesWaitingIsNotSilent) {
  SensorHealth h;
  h.onSample("replay", W(1), 0);
  h.onBacklog("replay", 1500 * kNsPerMs);  // throttled by back-pressure, its queue full
  EXPECT_FALSE(h.stale("replay", 2000 * kNsPerMs));
  EXPECT_TRUE(h.stale("replay", 2600 * kNsPerMs));
}

TEST(SensorHealth, ProgressInItsOwnStatusKeepsAFilteredSensorFromBeingSilent) {
  SensorHealthOptions o;  // progress_stale_s 2.5: a status a second, one lost
  SensorHealth h(o);
  h.onProgress("elsewhere", 0);  // never delivered a model here: not a sensor of ours yet
  EXPECT_TRUE(h.sensors().empty());
  for (int i = 0; i < 10; ++i) h.onSample("a", W(1), i * 100 * kNsPerMs);
  h.onProgress("a", 1500 * kNsPerMs);  // its models went to other shards
  h.onProgress("a", 2500 * kNsPerMs);
  EXPECT_EQ(h.staleReason("a", 4900 * kNsPerMs), StaleReason::kNone);
  EXPECT_EQ(h.staleReason("a", 5100 * kNsPerMs), StaleReason::kSilent);  // no status said it published
  h.onLiveliness(W(1), false);
  EXPECT_EQ(h.staleReason("a", 3000 * kNsPerMs), StaleReason::kLivelinessLost) << "progress does not revive a dead writer";
}

TEST(SensorHealth, AnInstanceWithNoWritersIsStale) {
  SensorHealth h;
  h.onSample("a", W(1), 0);
  h.onInstanceNotAlive("a");
  EXPECT_EQ(h.staleReason("a", 10 * kNsPerMs), StaleReason::kLivelinessLost);
  EXPECT_TRUE(h.stale("never-seen", 0));
}

// A writer that lost its liveliness and regained it (blocked, then writing again):
// the listener's "regained" can be handled before the instance's NOT_ALIVE state,
// which reaches fusion with the samples. Its next sample makes it live again.
TEST(SensorHealth, AWriterThatRegainedLivelinessIsLiveAtItsNextSampleWhateverTheOrder) {
  SensorHealth h;
  for (int i = 0; i < 10; ++i) h.onSample("a", W(1), i * 100 * kNsPerMs);
  h.onLiveliness(W(1), false);
  h.onLiveliness(W(1), true);
  h.onInstanceNotAlive("a");  // taken after the listener's events
  EXPECT_EQ(h.staleReason("a", 1000 * kNsPerMs), StaleReason::kLivelinessLost);
  h.onSample("a", W(1), 1100 * kNsPerMs);
  EXPECT_EQ(h.staleReason("a", 1150 * kNsPerMs), StaleReason::kNone);
  EXPECT_TRUE(h.alive("a"));
}

// A killed process: its writer's lease expired (the listener), then fusion takes
// the samples that were still queued and the instance's NOT_ALIVE state. Those
// samples were received before the loss and do not revive the writer.
TEST(SensorHealth, QueuedSamplesTakenAfterTheLivelinessLossDoNotReviveTheWriter) {
  SensorHealth h;
  h.onSample("a", W(1), 0);
  h.onLiveliness(W(1), false);
  h.onSample("a", W(1), 10 * kNsPerMs);
  h.onSample("a", W(1), 20 * kNsPerMs);
  EXPECT_EQ(h.staleReason("a", 30 * kNsPerMs), StaleReason::kLivelinessLost);
  h.onInstanceNotAlive("a");
  EXPECT_EQ(h.staleReason("a", 40 * kNsPerMs), StaleReason::kLivelinessLost);
}

}  // namespace
}  // namespace tessera
