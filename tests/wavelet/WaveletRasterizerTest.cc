#include "wavelet/WaveletRasterizer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "wavelet/WaveletMap.h"
#include "wavelet/WaveletTestSupport.h"

namespace tessera {
namespace {

using namespace tessera::testing;

// --- Hierarchical rasterization against the dense reference -----------------------------

void ExpectRasterMatchesDense(const ScanSpec& spec, RasterAlgorithm algorithm, uint32_t seed, int scans,
                              double cell_m, bool repeat_pose, RasterStats* last_stats = nullptr) {
  std::mt19937 rng(seed);
  WaveletMap m(WaveletMapOptions{cell_m});
  Dense d;
  RasterOptions options;
  options.algorithm = algorithm;
  const float clamp = options.clamp_log_odds;
  const double extent = spec.radial.maxRange() + 1.0;
  const CellBounds area{static_cast<int64_t>(std::floor(-extent / cell_m)) - 2,
                        static_cast<int64_t>(std::floor(-extent / cell_m)) - 2,
                        static_cast<int64_t>(std::ceil(extent / cell_m)) + 2,
                        static_cast<int64_t>(std::ceil(extent / cell_m)) + 2};
  std::uniform_real_distribution<double> pos(-0.6, 0.6), yaw(-M_PI, M_PI);
  Pose2 pose{pos(rng), pos(rng), yaw(rng)};
  for (int s = 0; s < scans; ++s) {
    if (!repeat_pose) pose = {pos(rng), pos(rng), yaw(rng)};
    const PolarModel model = MakeDiracLike(spec, rng);
    RasterStats stats;
    ASSERT_TRUE(m.rasterize(model, pose, options, &stats).ok());
    if (last_stats != nullptr) *last_stats = stats;
    for (int64_t y = area.min_y; y < area.max_y; ++y)
      for (int64_t x = area.min_x; x < area.max_x; ++x) {
        const float u = ReferenceValueAt(model, pose, (x + 0.5) * cell_m, (y + 0.5) * cell_m);
        if (u == 0.0f) continue;
        float& v = d.v[{x, y}];
        v = algorithm == RasterAlgorithm::kLazy ? std::clamp(v + u, -clamp, clamp) : v + u;
      }
  }
  // Lazy stops and snaps may move a value near the clamp by up to 2e-6 * clamp (documented).
  ExpectMatches(m, d, area, kTol + (algorithm == RasterAlgorithm::kLazy ? 2e-6f * clamp : 0.0f));
  EXPECT_EQ(m.prune(), 0);
}

TEST(WaveletMapRasterTest, ExhaustiveMatchesDenseSum) {
  ExpectRasterMatchesDense(Laser180(), RasterAlgorithm::kExhaustive, 11, 8, 0.1, false);
}

TEST(WaveletMapRasterTest, LazyMatchesDenseClampedFusion) {
  ExpectRasterMatchesDense(Laser180(), RasterAlgorithm::kLazy, 12, 10, 0.1, false);
}

TEST(WaveletMapRasterTest, PerBeamEmptyValuesAndFineCells) {
  ScanSpec s = Laser180();
  s.per_beam_empty = true;
  s.radial = {0.0, 0.05, 60};
  ExpectRasterMatchesDense(s, RasterAlgorithm::kLazy, 13, 6, 0.05, false);
  ExpectRasterMatchesDense(s, RasterAlgorithm::kExhaustive, 14, 4, 0.05, false);
}

TEST(WaveletMapRasterTest, FullTurnClockwiseOverlappingBeamsWithFirstRange) {
  ScanSpec s;
  // 360 degrees clockwise, apertures wider than the step, nothing inside 0.35 m.
  s.beams = {M_PI, -2.0 * M_PI / 120, 120, 1.5 * 2.0 * M_PI / 120};
  s.radial = {0.35, 0.08, 45};
  ExpectRasterMatchesDense(s, RasterAlgorithm::kLazy, 15, 6, 0.07, false);
  ExpectRasterMatchesDense(s, RasterAlgorithm::kExhaustive, 16, 4, 0.07, false);
}

TEST(WaveletMapRasterTest, NarrowBeamsWithGaps) {
  ScanSpec s;
  s.beams = {-1.0, 0.05, 41, 0.02};
  s.radial = {0.0, 0.1, 30};
  ExpectRasterMatchesDense(s, RasterAlgorithm::kLazy, 17, 6, 0.05, false);
}

TEST(WaveletMapRasterTest, LazyStopsRefiningKnownEmptySpace) {
  // Paper 001 fig. 7(a): a field-of-view border that runs through space already known
  // to be empty brings no information. A full turn first saturates a disc; a half-turn
  // scan from the same place then has its borders inside that disc. Algorithm 2 stops
  // on the uniform clamped blocks there; Algorithm 1 refines the borders down to cells.
  const RadialGeometry radial{0.0, 0.1, 40};
  auto make = [&](const BeamGeometry& beams) {
    PolarModel model(beams, radial);
    for (int b = 0; b < beams.beam_count; ++b) {
      for (int i = 0; i < 30; ++i) model.at(b, i) = -2.2f;
      model.at(b, 30) = 3.1f;
    }
    return model;
  };
  const PolarModel full = make({-M_PI, 2.0 * M_PI / 180, 180, 2.0 * M_PI / 180});
  const PolarModel half = make({-M_PI / 2, M_PI / 90, 91, M_PI / 90});
  const Pose2 pose{0.013, -0.021, 0.3};
  RasterStats stats[2];
  for (RasterAlgorithm algorithm : {RasterAlgorithm::kLazy, RasterAlgorithm::kExhaustive}) {
    WaveletMap m(WaveletMapOptions{0.1});
    RasterOptions options;
    options.algorithm = algorithm;
    for (int k = 0; k < 5; ++k) ASSERT_TRUE(m.rasterize(full, pose, options).ok());
    RasterStats& st = stats[algorithm == RasterAlgorithm::kLazy ? 0 : 1];
    ASSERT_TRUE(m.rasterize(half, pose, options, &st).ok());
  }
  EXPECT_GT(stats[0].lazy_stops, 0);
  EXPECT_EQ(stats[1].lazy_stops, 0);
  EXPECT_LT(stats[0].cells_evaluated * 3, stats[1].cells_evaluated * 2)
      << "lazy " << stats[0].cells_evaluated << " exhaustive " << stats[1].cells_evaluated;
}

TEST(WaveletMapRasterTest, RejectsBadInput) {
  WaveletMap m;
  PolarModel model(Laser180().beams, Laser180().radial);
  model.at(3, 2) = NAN;
  EXPECT_FALSE(m.rasterize(model, {}, {}).ok());
  PolarModel fine(Laser180().beams, Laser180().radial);
  EXPECT_FALSE(m.rasterize(fine, {NAN, 0.0, 0.0}, {}).ok());
  RasterOptions bad;
  bad.clamp_log_odds = 0.0f;
  EXPECT_FALSE(m.rasterize(fine, {}, bad).ok());
  EXPECT_TRUE(m.rasterize(fine, {}, {}).ok());  // an all-zero model changes nothing
  EXPECT_EQ(m.observedCount(), 0);
}

}  // namespace
}  // namespace tessera
