#include "tf/PoseWaitQueue.h"
#include "tests/tf/TfTestSupport.h"

#include <gtest/gtest.h>

#include <vector>

namespace tessera {
namespace {

using tf_test::kS;

using Clock = std::chrono::steady_clock;

// A fake lookup: every stamp up to `known_until_ns` is posed; later ones are in the
// future (may arrive); stamps in `gaps` are refused for good.
struct FakeTree {
  int64_t known_until_ns = 0;
  std::vector<int64_t> gaps;
  SensorPoseResult operator()(const std::string&, int64_t stamp_ns) const {
    SensorPoseResult r;
    for (int64_t g : gaps)
      if (g == stamp_ns) {
        r.failure = LookupFailure::kGap;
        return r;
      }
    if (stamp_ns > known_until_ns) {
      r.failure = LookupFailure::kStampInFuture;
      return r;
    }
    r.outcome = PoseOutcome::kPosed;
    r.T_world_vehicle.x_m = static_cast<double>(stamp_ns) / kS;
    return r;
  }
};

struct Log {
  std::vector<int> posed, failed;
  std::vector<bool> waited;
  auto onPosed() {
    return [this](int id, const SensorPoseResult&, bool w) {
      posed.push_back(id);
      waited.push_back(w);
    };
  }
  auto onFailed() {
    return [this](int id, const SensorPoseResult&) { failed.push_back(id); };
  }
};

TEST(PoseWaitQueueOptions, RefusesNegativeNanAndEmptyQueues) {
  EXPECT_TRUE(PoseWaitQueueOptions{}.validate().ok());
  for (double w : {-1.0, double{NAN}, double{INFINITY}, 61.0}) EXPECT_FALSE((PoseWaitQueueOptions{w, 8}).validate().ok()) << w;
  EXPECT_FALSE((PoseWaitQueueOptions{0.2, 0}).validate().ok());
}

TEST(PoseWaitQueue, AReadingWhoseTransformComesLaterIsPosedThenAndCountedAsWaited) {
  PoseWaitQueue<int> q({0.2, 16});
  FakeTree tree{1 * kS, {}};
  Log log;
  const Clock::time_point t0{};
  q.push(1, "laser", 2 * kS, t0, log.onFailed());
  q.drain(t0, tree, log.onPosed(), log.onFailed());
  EXPECT_TRUE(log.posed.empty());
  EXPECT_EQ(q.size(), 1u);
  ASSERT_TRUE(q.nextDeadline().has_value());
  EXPECT_EQ(*q.nextDeadline(), t0 + std::chrono::milliseconds(200));
  tree.known_until_ns = 2 * kS;  // the transform arrives 0.1 s later
  q.drain(t0 + std::chrono::milliseconds(100), tree, log.onPosed(), log.onFailed());
  EXPECT_EQ(log.posed, std::vector<int>{1});
  EXPECT_EQ(log.waited, std::vector<bool>{true});
  EXPECT_TRUE(log.failed.empty());
  EXPECT_FALSE(q.nextDeadline().has_value());
}

TEST(PoseWaitQueue, AReadingPosedAtOnceHasNotWaited) {
  PoseWaitQueue<int> q({0.2, 16});
  Log log;
  q.push(7, "laser", 1 * kS, Clock::time_point{}, log.onFailed());
  q.drain(Clock::time_point{}, FakeTree{1 * kS, {}}, log.onPosed(), log.onFailed());
  EXPECT_EQ(log.posed, std::vector<int>{7});
  EXPECT_EQ(log.waited, std::vector<bool>{false});
}

TEST(PoseWaitQueue, AWaitThatRunsOutFailsTheReadingNeverPosesItLater) {
  PoseWaitQueue<int> q({0.2, 16});
  FakeTree tree{0, {}};
  Log log;
  const Clock::time_point t0{};
  q.push(1, "laser", 1 * kS, t0, log.onFailed());
  q.drain(t0 + std::chrono::milliseconds(199), tree, log.onPosed(), log.onFailed());
  EXPECT_TRUE(log.failed.empty());
  q.drain(t0 + std::chrono::milliseconds(200), tree, log.onPosed(), log.onFailed());
  EXPECT_EQ(log.failed, std::vector<int>{1});
  tree.known_until_ns = 5 * kS;
  q.drain(t0 + std::chrono::seconds(1), tree, log.onPosed(), log.onFailed());
  EXPECT_TRUE(log.posed.empty());
}

TEST(PoseWaitQueue, FinalFailuresLeaveAtOnceAndReadingsKeepTheirOrder) {
  PoseWaitQueue<int> q({0.2, 16});
  FakeTree tree{1 * kS, {2 * kS}};
  Log log;
  const Clock::time_point t0{};
  for (int i = 1; i <= 4; ++i) q.push(i, "laser", i * kS, t0, log.onFailed());
  // 1 posed; 2 in a gap (refused at once, no wait); 3 in the future holds 4 behind it.
  q.drain(t0, tree, log.onPosed(), log.onFailed());
  EXPECT_EQ(log.posed, std::vector<int>{1});
  EXPECT_EQ(log.failed, std::vector<int>{2});
  EXPECT_EQ(q.size(), 2u);
  tree.known_until_ns = 4 * kS;
  q.drain(t0 + std::chrono::milliseconds(50), tree, log.onPosed(), log.onFailed());
  EXPECT_EQ(log.posed, (std::vector<int>{1, 3, 4}));
  EXPECT_EQ(log.waited, (std::vector<bool>{false, true, false}));
}

TEST(PoseWaitQueue, AFullQueueGivesUpItsOldestReadingFirst) {
  PoseWaitQueue<int> q({0.2, 2});
  Log log;
  const Clock::time_point t0{};
  for (int i = 1; i <= 3; ++i) q.push(i, "laser", i * kS, t0, log.onFailed());
  EXPECT_EQ(log.failed, std::vector<int>{1});
  EXPECT_EQ(q.size(), 2u);
  q.drain(t0, FakeTree{3 * kS, {}}, log.onPosed(), log.onFailed());
  EXPECT_EQ(log.posed, (std::vector<int>{2, 3}));
}

}  // namespace
}  // namespace tessera
