#include "fusion/SensorQueues.h"

#include <gtest/gtest.h>

#include <vector>

namespace tessera {
namespace {

using Q = SensorQueues<int>;

SensorQueuesOptions Capacity(int n) {
  SensorQueuesOptions o;
  o.capacity_per_sensor = n;
  o.newest_wins_capacity = n;
  return o;
}

std::vector<std::pair<std::string, int>> PopAll(Q& q) {
  std::vector<std::pair<std::string, int>> out;
  while (auto p = q.popRoundRobin()) out.emplace_back(p->sensor_id, p->sample);
  return out;
}

TEST(SensorQueues, TakesRoundRobinAcrossSensors) {
  Q q(Capacity(8));
  for (int i = 1; i <= 3; ++i) q.push("a", i);
  q.push("b", 10);
  q.push("c", 20);
  const auto got = PopAll(q);
  const std::vector<std::pair<std::string, int>> want = {{"a", 1}, {"b", 10}, {"c", 20}, {"a", 2}, {"a", 3}};
  EXPECT_EQ(got, want);
  EXPECT_EQ(q.totalDepth(), 0u);
}

TEST(SensorQueues, NewestWinsDropsTheOldestAndCountsPerSensor) {
  Q q(Capacity(3), OverflowPolicy::kNewestWins);
  for (int i = 1; i <= 5; ++i) q.push("a", i);
  q.push("b", 100);
  EXPECT_EQ(q.counters("a")->dropped, 2u);
  EXPECT_EQ(q.counters("b")->dropped, 0u);
  EXPECT_EQ(q.totalDropped(), 2u);
  const auto got = PopAll(q);
  const std::vector<std::pair<std::string, int>> want = {{"a", 3}, {"b", 100}, {"a", 4}, {"a", 5}};
  EXPECT_EQ(got, want);
}

// A flooding sensor cannot delay another one by more than one sample.
TEST(SensorQueues, AFloodingSensorDoesNotDelayTheOthers) {
  Q q(Capacity(8), OverflowPolicy::kNewestWins);
  int served_b_after = -1;
  for (int round = 0; round < 50 && served_b_after < 0; ++round) {
    for (int i = 0; i < 100; ++i) q.push("flood", i);
    if (round == 10) q.push("b", 1);
    for (int k = 0; k < 2; ++k) {
      auto p = q.popRoundRobin();
      ASSERT_TRUE(p.has_value());
      if (p->sensor_id == "b") served_b_after = k;
    }
  }
  EXPECT_GE(served_b_after, 0);
  EXPECT_LE(q.counters("flood")->depth, 8u);
}

// Back-pressure as the fusion service runs it: the drain takes at most room() from
// the (DDS) backlog; a fast producer is throttled and nothing is lost or reordered.
TEST(SensorQueues, BackPressureNeverLosesASample) {
  Q q(Capacity(4));
  std::vector<int> backlog;  // what waits in DDS: the writer is blocked beyond it
  int next = 0, produced_limit = 10000;
  std::vector<int> fused;
  while (static_cast<int>(fused.size()) < produced_limit) {
    // The replaying writer refills the DDS history (64) as fast as it can.
    while (backlog.size() < 64 && next < produced_limit) backlog.push_back(next++);
    size_t room = q.room("replay");
    size_t take = std::min(room, backlog.size());
    for (size_t i = 0; i < take; ++i) q.push("replay", backlog[i]);
    backlog.erase(backlog.begin(), backlog.begin() + static_cast<long>(take));
    if (auto p = q.popRoundRobin()) fused.push_back(p->sample);
  }
  ASSERT_EQ(fused.size(), 10000u);
  for (int i = 0; i < 10000; ++i) ASSERT_EQ(fused[static_cast<size_t>(i)], i);
  EXPECT_EQ(q.totalDropped(), 0u);
  EXPECT_LE(q.counters("replay")->max_depth, 4u);
}

TEST(SensorQueuesDeathTest, PushingIntoAFullBackPressureQueueIsABug) {
  Q q(Capacity(1));
  q.push("a", 1);
  EXPECT_DEATH(q.push("a", 2), "invariant broken");
}

// A burst of 10,000 samples of 4 KB each (about one encoded Dirac scan) leaves
// capacity_per_sensor samples: memory bound = capacity x sample size, here 32 KB.
TEST(SensorQueues, ABurstOf10000SamplesStaysUnderTheBound) {
  SensorQueues<std::vector<uint8_t>> q(Capacity(8), OverflowPolicy::kNewestWins);
  for (int i = 0; i < 10000; ++i) q.push("burst", std::vector<uint8_t>(4096, static_cast<uint8_t>(i % 251)));
  size_t held_bytes = 0, held = 0;
  q.forEachQueued([&](const std::string&, const std::vector<uint8_t>& s) {
    held_bytes += s.capacity();
    ++held;
  });
  EXPECT_EQ(held, 8u);
  EXPECT_LE(held_bytes, 8u * 4096u);
  EXPECT_EQ(q.counters("burst")->dropped, 9992u);
  EXPECT_EQ(q.counters("burst")->pushed, 10000u);
  // The newest win: 9992..9999 remain, oldest first.
  for (int i = 9992; i < 10000; ++i) {
    auto p = q.popRoundRobin();
    ASSERT_TRUE(p.has_value());
    EXPECT_EQ(p->sample[0], static_cast<uint8_t>(i % 251));
  }
}

TEST(SensorQueues, SensorsJoinAndLeaveMidRun) {
  Q q(Capacity(4), OverflowPolicy::kNewestWins);
  q.push("a", 1);
  q.push("a", 2);
  EXPECT_EQ(q.popRoundRobin()->sensor_id, "a");
  q.push("b", 10);  // joins
  q.push("c", 20);  // joins
  EXPECT_EQ(q.popRoundRobin()->sensor_id, "b");
  const SensorQueueCounters c = q.remove("c");  // leaves with one sample queued
  EXPECT_EQ(c.dropped, 1u);
  EXPECT_EQ(q.sensorCount(), 2u);
  EXPECT_EQ(q.popRoundRobin()->sample, 2);
  EXPECT_FALSE(q.popRoundRobin().has_value());
  q.push("c", 30);  // comes back: a fresh queue
  EXPECT_EQ(q.popRoundRobin()->sample, 30);
  EXPECT_EQ(q.totalDepth(), 0u);
}

TEST(SensorQueues, PolicyIsPerSensor) {
  Q q(Capacity(2));
  q.setPolicy("live", OverflowPolicy::kNewestWins);
  EXPECT_EQ(q.policy("live"), OverflowPolicy::kNewestWins);
  EXPECT_EQ(q.policy("replay"), OverflowPolicy::kBackPressure);
  EXPECT_EQ(q.room("replay"), 2u);
  q.push("replay", 1);
  EXPECT_EQ(q.room("replay"), 1u);
  for (int i = 0; i < 5; ++i) q.push("live", i);
  EXPECT_EQ(q.counters("live")->dropped, 3u);
  EXPECT_FALSE((SensorQueuesOptions{0, 1}).validate().ok());
  EXPECT_FALSE((SensorQueuesOptions{4, 5}).validate().ok());
}

// The defaults: a replay may queue 8, a live sensor 2; a sensor switched from
// back-pressure to newest-wins sheds what it held beyond 2 on its next push.
TEST(SensorQueues, NewestWinsSensorsQueueLessAndShedOnSwitch) {
  Q q(SensorQueuesOptions{});
  for (int i = 0; i < 8; ++i) q.push("s", i);
  EXPECT_EQ(q.room("s"), 0u);
  q.setPolicy("s", OverflowPolicy::kNewestWins);
  EXPECT_EQ(q.room("s"), 0u);
  q.push("s", 8);
  EXPECT_EQ(q.counters("s")->depth, 2u);
  EXPECT_EQ(q.counters("s")->dropped, 7u);
  EXPECT_EQ(q.popRoundRobin()->sample, 7);
  EXPECT_EQ(q.popRoundRobin()->sample, 8);
}

}  // namespace
}  // namespace tessera
