#include "core/IntegerDivision.h"

#include <gtest/gtest.h>

#include "core/CellBounds.h"

namespace tessera {
namespace {

TEST(IntegerDivision, FloorAndCeilRoundTowardsTheirInfinityForEverySign) {
  EXPECT_EQ(FloorDiv(7, 2), 3);
  EXPECT_EQ(FloorDiv(-7, 2), -4);
  EXPECT_EQ(FloorDiv(7, -2), -4);
  EXPECT_EQ(FloorDiv(-7, -2), 3);
  EXPECT_EQ(FloorDiv(-1, 64), -1);  // cell -1 lies in chunk -1, not 0
  EXPECT_EQ(FloorDiv(-64, 64), -1);
  EXPECT_EQ(FloorDiv(-65, 64), -2);
  EXPECT_EQ(CeilDiv(7, 2), 4);
  EXPECT_EQ(CeilDiv(-7, 2), -3);
  EXPECT_EQ(CeilDiv(8, 2), 4);
  EXPECT_EQ(CeilDiv(-8, 2), -4);
  for (int64_t a = -300; a <= 300; ++a)
    for (int64_t b : {1, 3, 64, -5}) {
      const int64_t f = FloorDiv(a, b), c = CeilDiv(a, b);
      // f*b <= a < (f+1)*b for b > 0 (reversed for b < 0), and c = f or f + 1.
      if (b > 0) {
        EXPECT_LE(f * b, a);
        EXPECT_GT((f + 1) * b, a);
      } else {
        EXPECT_GE(f * b, a);
        EXPECT_LT((f + 1) * b, a);
      }
      EXPECT_EQ(c, a % b == 0 ? f : f + 1) << a << " / " << b;
    }
}

TEST(CellBounds, UnionAndIntersect) {
  const CellBounds a{0, 0, 4, 4}, b{2, -1, 6, 3}, far{10, 10, 12, 12};
  const CellBounds u = Union(a, b), i = Intersect(a, b);
  EXPECT_EQ(u.min_x, 0); EXPECT_EQ(u.min_y, -1); EXPECT_EQ(u.max_x, 6); EXPECT_EQ(u.max_y, 4);
  EXPECT_EQ(i.min_x, 2); EXPECT_EQ(i.min_y, 0); EXPECT_EQ(i.max_x, 4); EXPECT_EQ(i.max_y, 3);
  const CellBounds none = Intersect(a, far);
  EXPECT_TRUE(none.empty());
  EXPECT_EQ(none.min_x, 0); EXPECT_EQ(none.max_x, 0);  // canonical empty
  const CellBounds same = Union(CellBounds{}, a);
  EXPECT_EQ(same.min_x, a.min_x); EXPECT_EQ(same.max_y, a.max_y);
}

}  // namespace
}  // namespace tessera
