#include "wavelet/PolarFootprint.h"

#include <gtest/gtest.h>

#include <random>

#include "wavelet/WaveletTestSupport.h"

namespace tessera {
namespace {

using namespace tessera::testing;

TEST(WaveletMapRasterTest, FootprintValueAndClassesAgreeWithTheReference) {
  std::mt19937 rng(31);
  ScanSpec s = Laser180();
  s.per_beam_empty = true;
  const double cell = 0.05;
  for (int trial = 0; trial < 4; ++trial) {
    const PolarModel model = MakeDiracLike(s, rng);
    const Pose2 pose{0.3 * trial - 0.4, 0.11 * trial, -1.0 + 0.7 * trial};
    auto fp = PolarFootprint::Create(model, pose);
    ASSERT_TRUE(fp.ok());
    const CellBounds cb = fp->cellBounds(cell);
    int nonzero = 0;
    for (int64_t y = cb.min_y - 20; y < cb.max_y + 20; ++y)
      for (int64_t x = cb.min_x - 20; x < cb.max_x + 20; ++x) {
        const double px = (x + 0.5) * cell, py = (y + 0.5) * cell;
        const float want = ReferenceValueAt(model, pose, px, py);
        ASSERT_EQ(fp->valueAt(px, py), want) << x << "," << y;
        if (want != 0.0f) {
          ++nonzero;
          ASSERT_TRUE(x >= cb.min_x && x < cb.max_x && y >= cb.min_y && y < cb.max_y) << "outside cellBounds";
        }
      }
    EXPECT_GT(nonzero, 100);
    // Random boxes of cell centres: every class must hold for every centre inside.
    std::uniform_int_distribution<int64_t> px(cb.min_x - 10, cb.max_x + 10), py(cb.min_y - 10, cb.max_y + 10);
    int classes[4] = {0, 0, 0, 0};
    for (int k = 0; k < 3000; ++k) {
      const int64_t x0 = px(rng), y0 = py(rng), size = int64_t{1} << (rng() % 6);
      const BlockClassification c =
          fp->classify((x0 + 0.5) * cell, (y0 + 0.5) * cell, (x0 + size - 0.5) * cell, (y0 + size - 0.5) * cell);
      ++classes[static_cast<int>(c.kind)];
      if (c.kind == BlockKind::kMixed) continue;
      for (int64_t y = y0; y < y0 + size; ++y)
        for (int64_t x = x0; x < x0 + size; ++x) {
          const float v = ReferenceValueAt(model, pose, (x + 0.5) * cell, (y + 0.5) * cell);
          if (c.kind == BlockKind::kZero) {
            ASSERT_EQ(v, 0.0f);
          }
          if (c.kind == BlockKind::kUniform) {
            ASSERT_EQ(v, c.lo);
          }
          ASSERT_GE(v, c.lo);
          ASSERT_LE(v, c.hi);
        }
    }
    EXPECT_GT(classes[static_cast<int>(BlockKind::kZero)], 0);
    EXPECT_GT(classes[static_cast<int>(BlockKind::kUniform)], 0);
    EXPECT_GT(classes[static_cast<int>(BlockKind::kBounded)], 0);
  }
}

}  // namespace
}  // namespace tessera
