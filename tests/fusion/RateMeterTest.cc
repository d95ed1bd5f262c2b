#include "fusion/RateMeter.h"

#include <gtest/gtest.h>

namespace tessera {
namespace {

constexpr int64_t kMs = 1000000;

TEST(RateMeter, ATenHertzStreamReadsTenPerSecond) {
  RateMeter m;  // 2 s window, 20 buckets
  int64_t t = 1000 * kMs;
  for (int i = 0; i < 100; ++i, t += 100 * kMs) m.add(t);
  // 20 events in the last 2 s (+-1 from where the window's edges fall).
  EXPECT_NEAR(m.ratePerSecond(t - 100 * kMs), 10.0, 0.5);
  EXPECT_EQ(m.total(), 100u);
}

TEST(RateMeter, DecaysToZeroWhenTheStreamStops) {
  RateMeter m;
  int64_t t = 0;
  for (int i = 0; i < 50; ++i, t += 20 * kMs) m.add(t);
  EXPECT_GT(m.ratePerSecond(t), 20.0);
  EXPECT_NEAR(m.ratePerSecond(t + 1000 * kMs), 25.0, 2.6);  // half the window still holds events
  EXPECT_EQ(m.ratePerSecond(t + 2100 * kMs), 0.0);
  m.add(t + 10000 * kMs, 3);  // a late event after a long gap starts afresh
  EXPECT_NEAR(m.ratePerSecond(t + 10000 * kMs), 1.5, 1e-9);
}

TEST(RateMeter, OptionsAreValidated) {
  EXPECT_FALSE((RateMeterOptions{0.0, 10}).validate().ok());
  EXPECT_FALSE((RateMeterOptions{1.0, 0}).validate().ok());
  EXPECT_TRUE(RateMeterOptions{}.validate().ok());
}

}  // namespace
}  // namespace tessera
