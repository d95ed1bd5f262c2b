#include "core/FastAtan2.h"

#include <gtest/gtest.h>

namespace tessera {
namespace {

TEST(FastAtan2, WithinThreeNanoradiansEverywhere) {
  double worst = 0.0;
  // 1,000,000 directions round the circle at several radii, plus the axes.
  for (int i = 0; i < 1000000; ++i) {
    const double a = -M_PI + 2 * M_PI * (i + 0.37) / 1000000;
    for (double r : {1e-3, 1.0, 1e4}) {
      const double x = r * std::cos(a), y = r * std::sin(a);
      worst = std::max(worst, std::abs(FastAtan2(y, x) - std::atan2(y, x)));
    }
  }
  EXPECT_LT(worst, 3e-9);  // the series' truncation bound (see the header)
  EXPECT_DOUBLE_EQ(FastAtan2(0.0, 1.0), 0.0);
  EXPECT_NEAR(FastAtan2(1.0, 0.0), M_PI / 2, 1e-15);
  EXPECT_NEAR(FastAtan2(0.0, -1.0), M_PI, 1e-15);
  EXPECT_NEAR(FastAtan2(-1.0, 0.0), -M_PI / 2, 1e-15);
  EXPECT_EQ(FastAtan2(0.0, 0.0), 0.0);
}

}  // namespace
}  // namespace tessera
