// The Kinect models (components/KinectModel.h): sigma(z), the paper-002 models' shapes
// and the overlapping-cell rule.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "components/DepthImageIo.h"
#include "components/DepthScan.h"
#include "components/KinectModel.h"
#include "components/TelemetricModel.h"
#include "core/LogOdds.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------- σ(z), Table 5.1

TEST(KinectSigma, TableRowsInterpolationAndEnds) {
  EXPECT_DOUBLE_EQ(KinectDepthSigma(1.0), 0.0022);
  EXPECT_DOUBLE_EQ(KinectDepthSigma(2.0), 0.0077);
  EXPECT_DOUBLE_EQ(KinectDepthSigma(3.0), 0.0154);
  EXPECT_DOUBLE_EQ(KinectDepthSigma(4.0), 0.0229);
  EXPECT_DOUBLE_EQ(KinectDepthSigma(5.0), 0.0355);
  EXPECT_NEAR(KinectDepthSigma(2.5), (0.0077 + 0.0154) / 2, 1e-15);
  EXPECT_NEAR(KinectDepthSigma(4.2), 0.0229 + 0.2 * (0.0355 - 0.0229), 1e-15);
  EXPECT_DOUBLE_EQ(KinectDepthSigma(0.5), 0.0022);  // clamped below 1 m
  EXPECT_DOUBLE_EQ(KinectDepthSigma(0.0), 0.0022);
  EXPECT_NEAR(KinectDepthSigma(6.0), 0.0355 + 0.0126, 1e-15);  // last segment extended
  for (double z = 0.0; z < 10.0; z += 0.01) EXPECT_LE(KinectDepthSigma(z), KinectDepthSigma(z + 0.01) + 1e-15);
}

TEST(KinectSigma, TelemetricOptionsCarryTheSameSigma) {
  TelemetricModelOptions o = KinectTelemetricModelOptions(6.0, 0.05);
  ASSERT_TRUE(o.validate().ok()) << o.validate().error().ToString();
  EXPECT_EQ(o.elementary, ElementaryModel::kGaussian);
  EXPECT_EQ(o.cells, 120);
  ASSERT_EQ(o.sigma_table_m.size(), 6u);
  EXPECT_DOUBLE_EQ(o.sigma_table_m[2].second, 0.0154);
  EXPECT_DOUBLE_EQ(o.sigma_table_m.back().first, 6.0);
  EXPECT_DOUBLE_EQ(o.sigma_table_m.back().second, KinectDepthSigma(6.0));
  EXPECT_EQ(KinectTelemetricModelOptions(4.0, 0.05).sigma_table_m.size(), 5u);
  // The general Bayesian model runs with it: a reading at 3 m peaks at its cell.
  auto m = TelemetricModel::Create(o);
  ASSERT_TRUE(m.ok());
  auto z = m->readingFromRange(3.0);
  ASSERT_TRUE(z.ok());
  std::vector<double> l;
  m->evaluate(*z, l);
  const int peak = static_cast<int>(std::max_element(l.begin(), l.end()) - l.begin());
  EXPECT_NEAR(peak + 1, z->cell, 1);
  EXPECT_LT(l[10], 0.0);
}

// ---------------------------------------------------------------- the three models

struct ModelCase {
  KinectModelOptions o;
  float l_free, l_occ;
};

ModelCase Levels(KinectModelKind kind) {
  ModelCase c;
  c.o.kind = kind;
  c.l_free = static_cast<float>(LogOddsRelativeToPrior(c.o.p_free, c.o.prior));
  c.l_occ = static_cast<float>(LogOddsRelativeToPrior(c.o.p_occ, c.o.prior));
  return c;
}

// Hit at 2.02 m: cell 40 (]2.00, 2.05]); σ = 3 cm reaches cells 37..42 within 4σ.
constexpr double kHit = 2.02, kSigma = 0.03;
constexpr int kCells = 120, kHitCell = 40;

std::vector<float> Beam(const KinectModelOptions& o, double sigma = kSigma) {
  std::vector<float> v(kCells, 99.0f);  // every cell must be written
  FillKinectBeam(kHit, sigma, o, v);
  return v;
}

TEST(KinectModel, LogOddsAreRelativeToThePrior) {
  EXPECT_DOUBLE_EQ(LogOddsRelativeToPrior(0.5, 0.5), 0.0);
  EXPECT_NEAR(LogOddsRelativeToPrior(0.7, 0.5), std::log(0.7 / 0.3), 1e-15);
  EXPECT_NEAR(LogOddsRelativeToPrior(0.2, 0.2), 0.0, 1e-15);
  EXPECT_NEAR(LogOddsRelativeToPrior(0.7, 0.2), std::log(0.7 / 0.3) - std::log(0.25), 1e-15);
}

TEST(KinectModel, IdealIsFreeBeforeOccupiedAtNothingBehind) {
  const ModelCase c = Levels(KinectModelKind::kIdeal);
  const std::vector<float> v = Beam(c.o);
  for (int i = 0; i < kHitCell; ++i) EXPECT_EQ(v[i], c.l_free) << i;
  EXPECT_EQ(v[kHitCell], c.l_occ);
  for (int i = kHitCell + 1; i < kCells; ++i) EXPECT_EQ(v[i], 0.0f) << i;
  EXPECT_NEAR(c.l_free, std::log(0.4 / 0.6), 1e-6);
  EXPECT_NEAR(c.l_occ, std::log(0.7 / 0.3), 1e-6);
}

TEST(KinectModel, GaussianRisesBeforeAndDecaysBehindTheHit) {
  const ModelCase c = Levels(KinectModelKind::kGaussian);
  const std::vector<float> v = Beam(c.o);
  const KinectModelOptions& o = c.o;
  auto before = [&](double d) {
    return static_cast<float>(LogOddsRelativeToPrior(o.p_free + (o.p_occ - o.p_free) * std::exp(-d * d / (2 * kSigma * kSigma)), o.prior));
  };
  auto behind = [&](double d) {
    return static_cast<float>(LogOddsRelativeToPrior(o.prior + (o.p_occ - o.prior) * std::exp(-d * d / (2 * kSigma * kSigma)), o.prior));
  };
  // Cells whose nearest point is beyond 4σ = 0.12 m keep the plain levels, exactly.
  for (int i = 0; i <= 36; ++i) EXPECT_EQ(v[i], c.l_free) << i;  // cell 36 ends at 1.85: d = 0.17
  EXPECT_FLOAT_EQ(v[37], before(0.12));                          // ends at 1.90: d = 0.12
  EXPECT_FLOAT_EQ(v[38], before(0.07));
  EXPECT_FLOAT_EQ(v[39], before(0.02));
  EXPECT_EQ(v[kHitCell], c.l_occ);
  EXPECT_FLOAT_EQ(v[41], behind(0.03));  // starts at 2.05
  EXPECT_FLOAT_EQ(v[42], behind(0.08));
  for (int i = 43; i < kCells; ++i) EXPECT_EQ(v[i], 0.0f) << i;  // starts at 2.15: d = 0.13 > 4σ
  // Shape: strictly rising to the hit, strictly falling behind it, behind > 0.
  for (int i = 37; i <= kHitCell; ++i) EXPECT_LT(v[i - 1], v[i]) << i;
  EXPECT_GT(v[41], v[42]);
  EXPECT_GT(v[42], 0.0f);
  EXPECT_LT(v[41], c.l_occ);
}

TEST(KinectModel, HalfGaussianIsTheGaussianBeforeTheHitOnly) {
  const std::vector<float> g = Beam(Levels(KinectModelKind::kGaussian).o);
  const ModelCase c = Levels(KinectModelKind::kHalfGaussian);
  const std::vector<float> h = Beam(c.o);
  for (int i = 0; i <= kHitCell; ++i) EXPECT_EQ(h[i], g[i]) << i;
  for (int i = kHitCell + 1; i < kCells; ++i) EXPECT_EQ(h[i], 0.0f) << i;
  EXPECT_GT(h[39], c.l_free);  // the uncertainty before the hit is kept
}

TEST(KinectModel, GaussiansBecomeIdealAsSigmaVanishes) {
  const std::vector<float> ideal = Beam(Levels(KinectModelKind::kIdeal).o);
  EXPECT_EQ(Beam(Levels(KinectModelKind::kGaussian).o, 1e-6), ideal);
  EXPECT_EQ(Beam(Levels(KinectModelKind::kHalfGaussian).o, 1e-6), ideal);
}

LaserScan SmallScan(std::vector<float> ranges, double first = 0.0, double step = 0.02) {
  LaserScan s;
  s.geometry.first_angle_rad = first;
  s.geometry.angle_increment_rad = step;
  s.geometry.beam_count = static_cast<int>(ranges.size());
  s.geometry.beam_aperture_rad = step;
  s.ranges_m = std::move(ranges);
  s.min_range_m = 0.5;
  s.max_range_m = 6.0;
  return s;
}

TEST(KinectModel, BuilderSortsBeamsAndScalesSigmaToTheRay) {
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  LaserScan scan = SmallScan({3.0f, nan, inf, 0.3f, -1.0f, 4.5f}, -0.5, 0.2);
  KinectModelOptions o;
  o.overlap = OverlapRule::kNone;
  KinectModelStats st;
  auto m = BuildKinectModel(scan, o, &st);
  ASSERT_TRUE(m.ok()) << m.error().ToString();
  EXPECT_EQ(m->radial().cell_count, 120);
  EXPECT_EQ(st.beams.beams_hit, 2);
  EXPECT_EQ(st.beams.beams_invalid, 3);  // NaN, below min, negative
  EXPECT_EQ(st.beams.beams_no_return, 1);
  for (int b : {1, 2, 3, 4}) EXPECT_EQ(m->extent(b), 0) << b;
  // Beam 5 at θ = 0.5 rad: σ of depth z = r cos θ, stretched by 1/cos θ along the ray.
  const double th = scan.geometry.angleOf(5);
  std::vector<float> expected(120);
  FillKinectBeam(4.5, KinectDepthSigma(4.5 * std::cos(th)) / std::cos(th), o, expected);
  EXPECT_EQ(std::vector<float>(m->beam(5), m->beam(5) + 120), expected);
  // No impact: free along the whole beam.
  o.no_return = NoReturnPolicy::kNoImpact;
  auto ni = BuildKinectModel(scan, o);
  ASSERT_TRUE(ni.ok());
  for (int i = 0; i < 120; ++i) EXPECT_FLOAT_EQ(ni->at(2, i), static_cast<float>(LogOddsRelativeToPrior(o.p_free, o.prior)));
  // Wrong sizes and levels are errors, not crashes.
  scan.ranges_m.pop_back();
  EXPECT_EQ(BuildKinectModel(scan, o).error().kind, ErrorKind::kInconsistent);
  KinectModelOptions bad;
  bad.p_free = 0.6;  // above the prior: "free" would add occupancy
  EXPECT_FALSE(bad.validate().ok());
  bad = {};
  bad.prior = 0.2;   // the thesis's low prior needs p_free below it
  EXPECT_FALSE(bad.validate().ok());
  bad.p_free = 0.1;
  EXPECT_TRUE(bad.validate().ok());
  EXPECT_EQ(ParseKinectModelKind("half-gaussian").value(), KinectModelKind::kHalfGaussian);
  EXPECT_FALSE(ParseKinectModelKind("bayes").ok());
}

// ---------------------------------------------------------------- overlapping cells

TEST(OverlappingCells, CartesianRuleKeepsHitCellsOccupied) {
  // 4x3 patch at cells x 10..13, y 5..7: one scan's updates after a warp.
  const CellBounds region{10, 5, 14, 8};
  std::vector<float> values(12, -0.4f);
  values[1 * 4 + 2] = -0.3f;  // (12, 6): a hit cell cleared by a neighbouring beam's free space
  values[2 * 4 + 3] = 1.2f;   // (13, 7): a hit cell already above l_occ (several hits)
  const std::vector<CellIndex> hits{{12, 6}, {13, 7}, {40, 40}};  // the last is outside the patch
  const std::vector<float> before = values;
  EXPECT_EQ(ApplyOverlappingCellRule(hits, 0.85f, region, values), 1);
  EXPECT_EQ(values[1 * 4 + 2], 0.85f);
  EXPECT_EQ(values[2 * 4 + 3], 1.2f);
  for (size_t i = 0; i < values.size(); ++i)
    if (i != 1 * 4 + 2) {
      EXPECT_EQ(values[i], before[i]) << i;  // free cells stay free
    }
}

TEST(OverlappingCells, HitCellsAreWorldCellsOfTheHits) {
  LaserScan scan = SmallScan({1.02f, 1.03f, std::numeric_limits<float>::infinity(), 0.2f}, 0.001, 0.001);
  scan.T_world_vehicle = Pose2{10.0, -2.0, M_PI / 2};  // facing +y from (10, -2)
  const std::vector<CellIndex> hits = ScanHitCells(scan, 0.05);
  // Both hits at about (10 - 0.001..0.002, -2 + 1.02..1.03): cell x 199, y floor(-0.98 / 0.05) = -20;
  // the no-return and below-min beams have no hit cell.
  ASSERT_EQ(hits.size(), 1u);
  EXPECT_EQ(hits[0], (CellIndex{199, -20}));
}

TEST(OverlappingCells, PolarRuleRemovesNeighbourFreeSpaceFromHitCells) {
  // A corner seen from the origin facing +x, 5 cm grid: beam A (0 rad) hits at 1.02 m,
  // in world cell (20, 0) = [1.00, 1.05) x [0, 0.05). Beam B (0.02 rad) passes through
  // that cell (its radial cell 20, centre 1.025 m: (1.0248, 0.0205)) to a hit at 3 m.
  LaserScan scan = SmallScan({1.02f, 3.0f}, 0.0, 0.02);
  KinectModelOptions o;
  o.kind = KinectModelKind::kIdeal;
  o.overlap = OverlapRule::kNone;
  auto plain = BuildKinectModel(scan, o);
  o.overlap = OverlapRule::kProtectHitCells;
  KinectModelStats st;
  auto kept = BuildKinectModel(scan, o, &st);
  ASSERT_TRUE(plain.ok() && kept.ok());
  EXPECT_LT(plain->at(1, 20), 0.0f);  // without the rule B clears A's hit cell
  EXPECT_EQ(kept->at(1, 20), 0.0f);   // with it, B says nothing there
  EXPECT_EQ(st.cells_protected, 1);
  for (int b = 0; b < 2; ++b)
    for (int i = 0; i < 120; ++i)
      if (!(b == 1 && i == 20)) {
        EXPECT_EQ(kept->at(b, i), plain->at(b, i)) << b << " " << i;
      }
}

}  // namespace
}  // namespace tessera
