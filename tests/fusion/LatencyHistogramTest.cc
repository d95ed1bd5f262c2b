#include "fusion/LatencyHistogram.h"

#include <gtest/gtest.h>

#include <cmath>

namespace tessera {
namespace {

TEST(LatencyHistogram, PercentilesWithinOneBin) {
  LatencyHistogram h;
  for (int i = 1; i <= 1000; ++i) h.add(0.01 * i);  // 0.01 .. 10 ms, uniform
  const double bin = std::pow(10.0, 1.0 / LatencyHistogram::kBinsPerDecade);  // 4.7 % wide
  EXPECT_GE(h.quantileMs(0.5), 5.0);
  EXPECT_LE(h.quantileMs(0.5), 5.0 * bin);
  EXPECT_GE(h.quantileMs(0.99), 9.9);
  EXPECT_LE(h.quantileMs(0.99), 9.9 * bin);
  EXPECT_EQ(h.count(), 1000u);
}

TEST(LatencyHistogram, EmptyAndOutOfRange) {
  LatencyHistogram h;
  EXPECT_EQ(h.quantileMs(0.5), 0.0);
  h.add(-1.0);  // a clock step: counted in the first bin
  h.add(1e9);   // beyond 100 s: the last bin
  EXPECT_LE(h.quantileMs(0.0), 0.011);
  EXPECT_NEAR(h.quantileMs(1.0), 1e5, 1e-6);
}

// The Prometheus buckets count exactly at their bounds (le: a value on a bound is in
// its bucket), and the sum is exact; a NaN counts in the first bucket but not the sum.
TEST(LatencyHistogram, BucketsAtFixedBoundsAndSum) {
  LatencyHistogram h;
  h.add(0.5);
  h.add(2.0);   // on the bound: le 2
  h.add(2.5);   // le 5
  h.add(5e3);   // +Inf only
  h.add(NAN);
  const auto c = h.cumulativeBuckets();
  ASSERT_EQ(c.size(), LatencyHistogram::kBucketBoundsMs.size() + 1);
  EXPECT_EQ(c[0], 2u);  // le 1: 0.5 and the NaN
  EXPECT_EQ(c[1], 3u);  // le 2
  EXPECT_EQ(c[2], 4u);  // le 5
  EXPECT_EQ(c[9], 4u);  // le 1000
  EXPECT_EQ(c[10], 5u);
  EXPECT_EQ(c[10], h.count());
  EXPECT_DOUBLE_EQ(h.sumMs(), 0.5 + 2.0 + 2.5 + 5e3);
}

}  // namespace
}  // namespace tessera
