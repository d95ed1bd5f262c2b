#include "fusion/StageTimes.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace tessera {
namespace {

TEST(StageLaps, EachLapChargesTheTimeSinceThePreviousOneToItsStage) {
  StageLaps laps;
  laps.start(1000);
  laps.lap(FusionStage::kWait, 1500);
  laps.lap(FusionStage::kTake, 1600);
  laps.lap(FusionStage::kWait, 2600);
  laps.lap(FusionStage::kWarp, 2650);
  const StageTimes& t = laps.times();
  EXPECT_EQ(t.ns(FusionStage::kWait), 1500);
  EXPECT_EQ(t.ns(FusionStage::kTake), 100);
  EXPECT_EQ(t.ns(FusionStage::kWarp), 50);
  EXPECT_EQ(t.ns(FusionStage::kAdd), 0);
  // Every nanosecond from start to the last lap, once.
  EXPECT_EQ(t.totalNs(), 2650 - 1000);
  EXPECT_EQ(t.busyNs(), 150);
}

TEST(StageLaps, ALapBeforeAnyStartOnlyStarts) {
  StageLaps laps;
  laps.lap(FusionStage::kQueue, 5'000'000);
  EXPECT_EQ(laps.times().totalNs(), 0);
  laps.lap(FusionStage::kAdd, 5'000'070);
  EXPECT_EQ(laps.times().ns(FusionStage::kAdd), 70);
}

TEST(StageTimes, SleepingStagesAreNotBusyNegativeDurationsCountZeroAndTimesAdd) {
  StageTimes a;
  a.add(FusionStage::kDecode, 10);
  a.add(FusionStage::kLaneWait, 20);
  a.add(FusionStage::kWait, 40);
  a.add(FusionStage::kPublish, -5);
  EXPECT_EQ(a.ns(FusionStage::kPublish), 0);
  EXPECT_EQ(a.busyNs(), 10);
  StageTimes b;
  b.add(FusionStage::kDecode, 1);
  b.add(FusionStage::kStatus, 2);
  a += b;
  EXPECT_EQ(a.ns(FusionStage::kDecode), 11);
  EXPECT_EQ(a.ns(FusionStage::kStatus), 2);
  EXPECT_EQ(a.totalNs(), 73);
  EXPECT_EQ(a.busyNs(), 13);
}

TEST(StageTimes, EveryStageHasItsOwnName) {
  std::set<std::string> names;
  for (FusionStage s : kFusionStages) names.insert(std::string(ToString(s)));
  EXPECT_EQ(names.size(), kFusionStageCount);
  EXPECT_EQ(ToString(FusionStage::kLaneWait), "lane_wait");
  EXPECT_EQ(names.count("unknown"), 0u);
}

}  // namespace
}  // namespace tessera
