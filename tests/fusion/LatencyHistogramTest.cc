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

}  // namespace
}  // namespace tessera
