#include "components/DiracModel.h"

#include <gtest/gtest.h>

#include <utility>

#include <cmath>

namespace tessera {
namespace {

// eq. 7-8 with the error model, evaluated directly in double precision for small n.
double Occ(int z, int p, double u, double pon, int n) {
  const double e = (1 - pon) / (n + 1);
  const double base = z < p ? std::pow(u, z - 1) * (1 - u) : (z == p ? std::pow(u, z - 1) : 0.0);
  return pon * base + e;
}
double Emp(int z, int p, double u, double pon, int n) {
  const double e = (1 - pon) / (n + 1);
  const double base = z < p ? std::pow(u, z - 1) * (1 - u) : (z == p ? 0.0 : std::pow(u, z - 2) * (1 - u));
  return pon * base + e;
}

TEST(DiracModel, ClosedFormMatchesEquations7And8) {
  const int n = 40;
  for (double u : {0.5, 0.9, 0.999}) {
    for (double pon : {0.6, 0.95}) {
      for (int z : {2, 7, 40}) {
        const DiracBeamValues d = DiracLogOdds(z, n, u, pon);
        // 1e-12: both sides are a handful of double operations on values ~1e-3..1.
        EXPECT_NEAR(d.log_odds_at_hit, std::log(Occ(z, z, u, pon, n) / Emp(z, z, u, pon, n)), 1e-12);
        EXPECT_NEAR(d.log_odds_before_hit, std::log(Occ(z, 1, u, pon, n) / Emp(z, 1, u, pon, n)), 1e-12);
      }
    }
  }
}

TEST(DiracModel, HalfPriorWithoutErrorsGivesCertainty) {
  // u = 1/2, p_on = 1: posterior 1 at the hit, 0 before it (docs/models.md §2).
  const DiracBeamValues d = DiracLogOdds(10, 100, 0.5, 1.0);
  EXPECT_EQ(d.log_odds_at_hit, INFINITY);
  EXPECT_EQ(d.log_odds_before_hit, -INFINITY);
}

TEST(DiracModel, StableForFarReadings) {
  // u^4000 underflows in linear space; the log-space form stays finite.
  const DiracBeamValues d = DiracLogOdds(4000, 4000, 0.5, 0.9);
  EXPECT_TRUE(std::isfinite(d.log_odds_at_hit));
  EXPECT_TRUE(std::isfinite(d.log_odds_before_hit));
  EXPECT_NEAR(d.log_odds_at_hit, 0.0, 1e-9);  // the hit is then no stronger than the error floor
}

LaserScan ThreeBeams(std::vector<float> r) {
  LaserScan s;
  s.geometry = {-0.1, 0.1, 3, 0.1};
  s.ranges_m = std::move(r);
  s.max_range_m = 10.0;
  return s;
}

TEST(DiracModel, BuildsPiecewiseConstantBeams) {
  DiracModelOptions o;
  o.range_cell_m = 0.5;
  ModelBuildStats st;
  auto m = BuildDiracModel(ThreeBeams({2.2f, 10.0f, 1.0f}), o, &st);
  ASSERT_TRUE(m.ok()) << m.error().ToString();
  EXPECT_EQ(m->radial().cell_count, 20);
  const DiracBeamValues d = DiracLogOdds(5, 20, o.prior_empty, o.p_on);  // 2.2 m is in ]2.0, 2.5]: cell 5
  for (int i = 0; i < 4; ++i) EXPECT_FLOAT_EQ(m->at(0, i), static_cast<float>(d.log_odds_before_hit));
  EXPECT_FLOAT_EQ(m->at(0, 4), static_cast<float>(d.log_odds_at_hit));
  for (int i = 5; i < 20; ++i) EXPECT_EQ(m->at(0, i), 0.0f);
  EXPECT_EQ(m->extent(1), 0);  // no return, discarded by default
  EXPECT_EQ(m->extent(2), 2);  // 1.0 m is the far edge of cell 2
  EXPECT_EQ(st.beams_hit, 2);
  EXPECT_EQ(st.beams_no_return, 1);
}

TEST(DiracModel, NoImpactPolicyClearsTheWholeBeam) {
  DiracModelOptions o;
  o.range_cell_m = 0.5;
  o.no_return = NoReturnPolicy::kNoImpact;
  auto m = BuildDiracModel(ThreeBeams({2.2f, 10.0f, 1.0f}), o);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->extent(1), 20);
  EXPECT_LT(m->at(1, 19), 0.0f);
}

TEST(DiracModel, BadReadingsAreCountedAndDropped) {
  ModelBuildStats st;
  auto m = BuildDiracModel(ThreeBeams({NAN, -1.0f, INFINITY}), DiracModelOptions{}, &st);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(st.beams_invalid, 2);      // NaN and negative
  EXPECT_EQ(st.beams_no_return, 1);    // +inf is beyond the maximum
  EXPECT_EQ(m->informativeRange(), 0.0);
}

// The extents the builder records while it writes (PolarModel::setWrittenExtent)
// equal a full scan of each beam, for hits, no returns (both policies) and invalid
// readings.
TEST(DiracModel, RecordedExtentsEqualAFullScan) {
  for (NoReturnPolicy policy : {NoReturnPolicy::kDiscard, NoReturnPolicy::kNoImpact}) {
    DiracModelOptions o;
    o.range_cell_m = 0.5;
    o.no_return = policy;
    auto m = BuildDiracModel(ThreeBeams({2.2f, 10.0f, NAN}), o);
    ASSERT_TRUE(m.ok());
    EXPECT_TRUE(m->extentsCached());
    for (int b = 0; b < 3; ++b) EXPECT_EQ(m->extent(b), CountInformativeCells(std::as_const(*m).beam(b), 20)) << b;
  }
}

TEST(DiracModel, InconsistentScanIsAnError) {
  auto m = BuildDiracModel(ThreeBeams({1.0f, 2.0f}), DiracModelOptions{});
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.error().kind, ErrorKind::kInconsistent);
  EXPECT_NE(m.error().message.find("2 ranges"), std::string::npos);
}

// Each count is valid alone (a ROS 2 LaserScan may carry 65535 beams to 3 km); the
// model they make together would not fit in memory, so it is refused before allocating.
TEST(DiracModel, AModelOverTheCellLimitIsRefusedBeforeAllocating) {
  LaserScan s;
  s.geometry = {-M_PI, 2.0 * M_PI / 4097, 4097, 2.0 * M_PI / 4097};
  s.ranges_m.assign(4097, 1.0f);
  DiracModelOptions o;
  s.max_range_m = 4096 * o.range_cell_m;  // 4097 x 4096 cells: just over the 2^24 limit
  auto m = BuildDiracModel(s, o);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.error().kind, ErrorKind::kOutOfRange);
  EXPECT_NE(m.error().message.find("4097 beams x 4096 cells"), std::string::npos) << m.error().message;
  s.geometry.beam_count = 4096;  // 4096 x 4096 = 2^24 cells: at the limit, accepted
  s.geometry.angle_increment_rad = s.geometry.beam_aperture_rad = 2.0 * M_PI / 4096;
  s.ranges_m.resize(4096);
  EXPECT_TRUE(BuildDiracModel(s, o).ok());
}

TEST(DiracModel, OptionsAreValidated) {
  DiracModelOptions o;
  o.prior_empty = 1.0;
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.p_on = 1.5;
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.range_cell_m = 0.0;
  EXPECT_FALSE(o.validate().ok());
  EXPECT_TRUE(DiracModelOptions{}.validate().ok());
}

}  // namespace
}  // namespace tessera
