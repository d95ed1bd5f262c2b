#include "wavelet/HaarStep.h"

#include <gtest/gtest.h>

namespace tessera {
namespace {

TEST(HaarStepTest, ForwardThenInverseGivesTheChildrenBack) {
  // a=8 b=10 c=9 d=5: s = 8, dx = (a-b+c-d)/4 = 0.5, dy = (a+b-c-d)/4 = 1, dxy = -1.5.
  const double c[4] = {8.0, 10.0, 9.0, 5.0};
  double s = 0.0, d[3];
  haar::Forward(c, s, d);
  EXPECT_EQ(s, 8.0);
  EXPECT_EQ(d[0], 0.5);
  EXPECT_EQ(d[1], 1.0);
  EXPECT_EQ(d[2], -1.5);
  const float df[3] = {static_cast<float>(d[0]), static_cast<float>(d[1]), static_cast<float>(d[2])};
  double back[4];
  haar::Inverse(s, df, back);
  for (int q = 0; q < 4; ++q) {
    EXPECT_EQ(back[q], c[q]) << q;
    EXPECT_EQ(haar::ChildOf(s, df, q), c[q]) << q;
  }
}

TEST(HaarStepTest, EqualChildrenGiveExactlyZeroDetails) {
  // What lossless pruning relies on: no rounding residue for a uniform block.
  const double c[4] = {-6.999999, -6.999999, -6.999999, -6.999999};
  double s = 0.0, d[3];
  haar::Forward(c, s, d);
  EXPECT_EQ(s, c[0]);
  const float df[3] = {static_cast<float>(d[0]), static_cast<float>(d[1]), static_cast<float>(d[2])};
  EXPECT_TRUE(haar::IsZero(df));
}

}  // namespace
}  // namespace tessera
