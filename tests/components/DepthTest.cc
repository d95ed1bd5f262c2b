// Depth frames to scans to Kinect models (components/DepthScan.h, KinectModel.h,
// DepthImageIo.h): synthetic images with exact answers, the paper-002 models'
// shapes, the overlapping-cell rule, and the real TUM and NYU frames of shared/data.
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

// TUM freiburg1 calibrated intrinsics (camera.yaml).
constexpr PinholeIntrinsics kTum{517.306408, 516.469215, 318.643040, 255.313989};

DepthImage Uniform(float z, int w = 640, int h = 480) {
  DepthImage im;
  im.width = w;
  im.height = h;
  im.depth_m.assign(static_cast<size_t>(w) * static_cast<size_t>(h), z);
  return im;
}

void Set(DepthImage& im, int u, int v, float z) { im.depth_m[static_cast<size_t>(v) * static_cast<size_t>(im.width) + static_cast<size_t>(u)] = z; }

DepthScanner MakeScanner(const DepthScanOptions& o = {}, const PinholeIntrinsics& k = kTum) {
  auto s = DepthScanner::Create(640, 480, k, o);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().ToString());
  return std::move(*s);
}

std::string TempPath(const std::string& name) { return (fs::path(::testing::TempDir()) / ("tessera_depth_" + name)).string(); }

void WriteBytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

std::vector<uint8_t> Pgm(const std::string& header, const std::vector<uint16_t>& samples) {
  std::vector<uint8_t> b(header.begin(), header.end());
  for (uint16_t s : samples) {
    b.push_back(static_cast<uint8_t>(s & 0xff));
    b.push_back(static_cast<uint8_t>(s >> 8));
  }
  return b;
}

// ---------------------------------------------------------------- pinhole → scan

TEST(DepthScan, BeamsIncreaseInAngleAndCoverEveryUsedColumnOnce) {
  const DepthScanner s = MakeScanner();
  const BeamGeometry& g = s.geometry();
  ASSERT_EQ(g.beam_count, 632);  // 640 columns less the 8-column null band
  EXPECT_GT(g.angle_increment_rad, 0.0);
  // Span: outermost used column centre to outermost column centre, exactly.
  EXPECT_DOUBLE_EQ(g.first_angle_rad, std::atan((kTum.cx_px - 631) / kTum.fx_px));
  EXPECT_NEAR(g.angleOf(631), std::atan(kTum.cx_px / kTum.fx_px), 1e-12);
  EXPECT_GT(s.columnAngle(0), 0.0);    // left of the image looks left (+y)
  EXPECT_LT(s.columnAngle(639), 0.0);
  // Beam b's columns run right to left as b grows; together they are 0..631 with no gap.
  std::vector<int> fed(632, 0);
  for (int b = 0; b < 632; ++b) {
    ASSERT_LE(s.firstColumnOf(b), s.lastColumnOf(b));
    for (int u = s.firstColumnOf(b); u <= s.lastColumnOf(b); ++u) ++fed[static_cast<size_t>(u)];
    if (b > 0) {
      EXPECT_LE(s.firstColumnOf(b), s.firstColumnOf(b - 1));
    }
  }
  for (int u = 0; u < 632; ++u) EXPECT_GE(fed[static_cast<size_t>(u)], 1) << "column " << u << " feeds no beam";
  // Resampling error: within about half a centre column (0.5 / fx = 0.967 mrad), far
  // below the 11.7 mrad a best-fit uniform increment would have (DepthScan.h).
  EXPECT_LT(s.maxAngleErrorRad(), 1.0e-3);
  EXPECT_GT(s.maxAngleErrorRad(), 0.0);
}

TEST(DepthScan, FlatWallGivesTheExactPinholeRanges) {
  const DepthScanner s = MakeScanner();
  DepthScanStats st;
  auto scan = s.scan(Uniform(2.0f), &st);
  ASSERT_TRUE(scan.ok()) << scan.error().ToString();
  EXPECT_EQ(st.beams_hit, 632);
  EXPECT_EQ(st.beams_no_data + st.beams_no_return, 0);
  EXPECT_EQ(scan->min_range_m, 0.5);
  EXPECT_EQ(scan->max_range_m, 6.0);
  for (int b = 0; b < 632; ++b) {
    // Nearest of the beam's columns: the one closest to the optical axis. Same
    // arithmetic as the scanner (z/cos θ = z·sqrt(1 + t²), rounded to float): exact.
    float expected = std::numeric_limits<float>::infinity();
    double theta_used = 0.0;
    for (int u = s.firstColumnOf(b); u <= s.lastColumnOf(b); ++u) {
      const double t = (kTum.cx_px - u) / kTum.fx_px;
      const float r = static_cast<float>(2.0f * std::sqrt(1.0 + t * t));
      if (r < expected) expected = r, theta_used = std::atan(t);
    }
    const float r = scan->ranges_m[static_cast<size_t>(b)];
    ASSERT_EQ(r, expected) << "beam " << b;
    // The wall is at depth 2: x = r cos θ of the column (float rounding of r: 2.4e-7 relative).
    EXPECT_NEAR(r * std::cos(theta_used), 2.0, 1e-6);
    EXPECT_NEAR(2.0 / std::cos(theta_used), r, 1e-6);
  }
  // The edges are 1/cos(31.6°) = 1.174 times farther than the centre.
  EXPECT_NEAR(scan->ranges_m.back(), 2.0 * std::hypot(1.0, kTum.cx_px / kTum.fx_px), 1e-6);
}

TEST(DepthScan, AnObstacleLeftOfCentreLandsOnTheLeftBeam) {
  const DepthScanner s = MakeScanner();
  DepthImage im = Uniform(3.0f);
  Set(im, 100, s.principalRow(), 1.0f);
  auto scan = s.scan(im);
  ASSERT_TRUE(scan.ok());
  const auto it = std::min_element(scan->ranges_m.begin(), scan->ranges_m.end());
  const int b = static_cast<int>(it - scan->ranges_m.begin());
  EXPECT_LE(s.firstColumnOf(b), 100);
  EXPECT_GE(s.lastColumnOf(b), 100);
  EXPECT_GT(s.geometry().angleOf(b), 0.0);
  EXPECT_NEAR(s.geometry().angleOf(b), s.columnAngle(100), s.maxAngleErrorRad());
  EXPECT_FLOAT_EQ(*it, static_cast<float>(1.0 * std::hypot(1.0, (kTum.cx_px - 100) / kTum.fx_px)));
}

TEST(DepthScan, BandSelectionTakesTheNearestRowInTheBand) {
  DepthImage im = Uniform(3.0f);
  const int v0 = 255;  // round(cy = 255.31)
  Set(im, 300, v0 + 3, 1.5f);  // nearer, 3 rows below the principal row
  for (int u = 400; u < 410; ++u) Set(im, u, v0, 0.0f);  // a hole in the principal row...
  Set(im, 405, v0 - 1, 2.0f);                           // ...seen by the row above

  const DepthScanner principal = MakeScanner();
  EXPECT_EQ(principal.principalRow(), v0);
  auto p = principal.scan(im);
  ASSERT_TRUE(p.ok());
  DepthScanOptions band2;
  band2.rows = DepthScanOptions::RowSelection::kNearestInBand;
  band2.band_half_height_px = 2;
  DepthScanOptions band3 = band2;
  band3.band_half_height_px = 3;
  const DepthScanner s2 = MakeScanner(band2), s3 = MakeScanner(band3);
  EXPECT_EQ(s3.firstRow(), v0 - 3);
  EXPECT_EQ(s3.lastRow(), v0 + 3);
  auto b2 = s2.scan(im);
  auto b3 = s3.scan(im);
  ASSERT_TRUE(b2.ok() && b3.ok());

  auto beam_of = [](const DepthScanner& s, int u) {
    for (int b = 0; b < s.geometry().beam_count; ++b)
      if (s.firstColumnOf(b) <= u && u <= s.lastColumnOf(b)) return b;
    return -1;
  };
  const int b300 = beam_of(principal, 300);
  const float r15 = static_cast<float>(1.5f * std::hypot(1.0, (kTum.cx_px - 300) / kTum.fx_px));
  EXPECT_GT(p->ranges_m[static_cast<size_t>(b300)], 3.0f);  // principal row: only the wall
  EXPECT_GT(b2->ranges_m[static_cast<size_t>(b300)], 3.0f); // band ±2 does not reach row +3
  EXPECT_EQ(b3->ranges_m[static_cast<size_t>(b300)], r15);  // band ±3 does, and the nearest wins
  // The hole: the principal row has no data for beams fed only by columns 400..409;
  // the band fills the one fed by column 405 from the row above.
  const int b405 = beam_of(principal, 405);
  EXPECT_TRUE(std::isnan(p->ranges_m[static_cast<size_t>(b405)]));
  EXPECT_FLOAT_EQ(b2->ranges_m[static_cast<size_t>(b405)], static_cast<float>(2.0f * std::hypot(1.0, (kTum.cx_px - 405) / kTum.fx_px)));
}

TEST(DepthScan, NullBandColumnsGetNoBeam) {
  DepthImage im = Uniform(3.0f);
  for (int v = 0; v < 480; ++v)
    for (int u = 632; u < 640; ++u) Set(im, u, v, 1.0f);  // would be the nearest if used
  DepthScanStats st;
  auto scan = MakeScanner().scan(im, &st);
  ASSERT_TRUE(scan.ok());
  EXPECT_EQ(st.columns_null_band, 8);
  EXPECT_EQ(st.beams, 632);
  for (float r : scan->ranges_m) EXPECT_GT(r, 3.0f);
  DepthScanOptions none;
  none.null_band_right_px = 0;
  auto all = MakeScanner(none).scan(im, &st);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all->geometry.beam_count, 640);
  EXPECT_EQ(st.columns_null_band, 0);
  EXPECT_LT(all->ranges_m.front(), 1.2f);  // the rightmost column is beam 0 (lowest angle)
}

TEST(DepthScan, MinAndMaxRangeAndNoData) {
  const DepthScanner s = MakeScanner();
  const int v0 = s.principalRow();
  DepthImage im = Uniform(3.0f);
  // Principal row: columns 0..99 below min (0.3 m), 100..199 beyond max (7 m), 200..299 no data (0 and NaN).
  for (int u = 0; u < 100; ++u) Set(im, u, v0, 0.3f);
  for (int u = 100; u < 200; ++u) Set(im, u, v0, 7.0f);
  for (int u = 200; u < 300; ++u) Set(im, u, v0, u % 2 ? 0.0f : std::numeric_limits<float>::quiet_NaN());
  DepthScanStats st;
  auto scan = s.scan(im, &st);
  ASSERT_TRUE(scan.ok());
  EXPECT_EQ(st.pixels_below_min, 100);
  EXPECT_EQ(st.pixels_beyond_max, 100);
  EXPECT_EQ(st.pixels_no_data, 100);
  EXPECT_EQ(st.beams_hit + st.beams_no_return + st.beams_no_data, 632);
  for (int b = 0; b < 632; ++b) {
    const float r = scan->ranges_m[static_cast<size_t>(b)];
    const int lo = s.firstColumnOf(b), hi = s.lastColumnOf(b);
    if (hi < 100 || (lo >= 200 && hi < 300)) {
      EXPECT_TRUE(std::isnan(r)) << b;  // invalid: no update
    } else if (lo >= 100 && hi < 200) {
      EXPECT_EQ(r, std::numeric_limits<float>::infinity()) << b;  // no return
    } else if (lo >= 300) {
      EXPECT_LT(r, 6.0f) << b;
    }
  }
  // 7 m at the principal row, 3 m in the band: the band's hit wins over "no return".
  DepthScanOptions band;
  band.rows = DepthScanOptions::RowSelection::kNearestInBand;
  band.band_half_height_px = 1;
  auto b = MakeScanner(band).scan(im);
  ASSERT_TRUE(b.ok());
  for (float r : b->ranges_m) EXPECT_LT(r, 4.0f);
}

TEST(DepthScan, OptionsAndSizesAreValidated) {
  DepthScanOptions o;
  o.band_half_height_px = 2;  // with the principal row
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.max_range_m = 0.4;
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.null_band_right_px = 639;
  EXPECT_FALSE(DepthScanner::Create(640, 480, kTum, o).ok());
  EXPECT_FALSE(DepthScanner::Create(640, 480, PinholeIntrinsics{0, 1, 1, 1}, {}).ok());
  auto wrong = MakeScanner().scan(Uniform(2.0f, 320, 240));
  ASSERT_FALSE(wrong.ok());
  EXPECT_EQ(wrong.error().kind, ErrorKind::kInconsistent);
  DepthImage broken = Uniform(2.0f);
  broken.depth_m.pop_back();
  EXPECT_EQ(MakeScanner().scan(broken).error().kind, ErrorKind::kInconsistent);
}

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

// ---------------------------------------------------------------- real data

const std::string kData = TESSERA_DATA_DIR;
const std::string kTumDir = kData + "/tum-rgbd-fr1-rpy";
const std::string kNyuDir = kData + "/nyu-depth-v2-raw-kinect";

TEST(TumData, CameraAndAssociations) {
  if (!fs::exists(kTumDir)) GTEST_SKIP() << "needs " << kTumDir;
  auto cam = ReadTumCameraYaml(kTumDir + "/camera.yaml");
  ASSERT_TRUE(cam.ok()) << cam.error().ToString();
  EXPECT_DOUBLE_EQ(cam->intrinsics.fx_px, 517.306408);  // the calibrated set, not ros_default's 525
  EXPECT_DOUBLE_EQ(cam->intrinsics.fy_px, 516.469215);
  EXPECT_DOUBLE_EQ(cam->intrinsics.cx_px, 318.643040);
  EXPECT_DOUBLE_EQ(cam->intrinsics.cy_px, 255.313989);
  EXPECT_EQ(cam->size.width, 640);
  EXPECT_EQ(cam->size.height, 480);
  EXPECT_DOUBLE_EQ(cam->depth_scale, 5000.0);
  auto frames = ReadTumAssociations(kTumDir + "/associations.txt");
  ASSERT_TRUE(frames.ok()) << frames.error().ToString();
  ASSERT_EQ(frames->size(), 30u);
  EXPECT_EQ(frames->front().depth_file, "depth/1305031229.528784.png");
  EXPECT_DOUBLE_EQ(frames->front().tx_m, 1.2989);
  EXPECT_DOUBLE_EQ(frames->front().qw, -0.4784);
  // The camera turns in place (README: ~125° of yaw through ±180°): positions within
  // a few cm, headings all in the back half-plane (|yaw| > 90°).
  for (const TumFrame& f : *frames) {
    auto p = TumGroundPose(f);
    ASSERT_TRUE(p.ok()) << p.error().ToString();
    EXPECT_NEAR(p->x_m, frames->front().tx_m, 0.2);
    EXPECT_NEAR(p->y_m, frames->front().ty_m, 0.2);
    EXPECT_GT(std::abs(p->yaw_rad), M_PI / 2);
  }
}

TEST(TumData, AllFramesLoadAndScan) {
  if (!fs::exists(kTumDir)) GTEST_SKIP() << "needs " << kTumDir;
  auto cam = ReadTumCameraYaml(kTumDir + "/camera.yaml");
  auto frames = ReadTumAssociations(kTumDir + "/associations.txt");
  ASSERT_TRUE(cam.ok() && frames.ok());
  auto scanner = DepthScanner::Create(640, 480, cam->intrinsics, {});
  ASSERT_TRUE(scanner.ok());
  float lo = 1e9f, hi = 0.0f;
  for (const TumFrame& f : *frames) {
    auto im = ReadTumDepthPng(kTumDir + "/" + f.depth_file, cam->depth_scale, cam->size);
    ASSERT_TRUE(im.ok()) << im.error().ToString();
    ASSERT_EQ(im->width, 640);
    ASSERT_EQ(im->height, 480);
    int64_t valid = 0;
    for (float z : im->depth_m)
      if (z > 0.0f) ++valid, lo = std::min(lo, z), hi = std::max(hi, z);
    const double fraction = static_cast<double>(valid) / (640.0 * 480.0);
    // README: 70.6-79.1 % valid per frame.
    EXPECT_GE(fraction, 0.705) << f.depth_file;
    EXPECT_LE(fraction, 0.792) << f.depth_file;
    DepthScanStats st;
    auto scan = scanner->scan(*im, &st);
    ASSERT_TRUE(scan.ok());
    // An office seen from 1.5 m with the camera pitched 20-50° down: the principal row
    // sees desks, walls and floor, so most beams hit within 6 m; the rest are holes.
    EXPECT_GE(st.beams_hit, 500) << f.depth_file;  // measured 531..599 of 632
    KinectModelStats ms;
    auto model = BuildKinectModel(*scan, KinectModelOptions{}, &ms);
    ASSERT_TRUE(model.ok()) << model.error().ToString();
    EXPECT_EQ(ms.beams.beams_hit, st.beams_hit);
    EXPECT_EQ(ms.beams.beams_invalid, st.beams_no_data);
    std::printf("%s: valid %.1f %%, beams hit %d, no return %d, no data %d, cells protected %lld\n",
                f.depth_file.c_str(), 100.0 * fraction, st.beams_hit, st.beams_no_return, st.beams_no_data,
                static_cast<long long>(ms.cells_protected));
  }
  // README: valid depth 0.678-9.539 m over the 30 frames (1/5000 m steps).
  EXPECT_NEAR(lo, 0.678, 0.0005);
  EXPECT_NEAR(hi, 9.539, 0.0005);
}

TEST(NyuData, RawDisparityFrame) {
  const std::string pgm = kNyuDir + "/NYU_depth.pgm";
  if (!fs::exists(pgm)) GTEST_SKIP() << "needs " << pgm;
  auto cal = ReadKinectCalibrationYaml(kNyuDir + "/kinect_disparity_calibration.yaml");
  ASSERT_TRUE(cal.ok()) << cal.error().ToString();
  EXPECT_DOUBLE_EQ(cal->disparity.depth_param1, 351.3);
  EXPECT_DOUBLE_EQ(cal->disparity.depth_param2, 1092.5);
  EXPECT_EQ(cal->disparity.no_reading_value, 2047);
  EXPECT_DOUBLE_EQ(cal->depth_intrinsics.fx_px, 5.8262448167737955e+02);  // depth_camera, not rgb_camera
  EXPECT_DOUBLE_EQ(cal->depth_intrinsics.cy_px, 2.3844389626620386e+02);
  DisparityStats st;
  auto im = ReadKinectRawDisparityPgm(pgm, cal->disparity, &st);
  ASSERT_TRUE(im.ok()) << im.error().ToString();
  EXPECT_EQ(im->width, 640);
  EXPECT_EQ(im->height, 480);
  EXPECT_EQ(st.min_raw, 839);  // README §3
  EXPECT_EQ(st.max_raw, 1040);
  EXPECT_EQ(st.no_reading, 22199);
  EXPECT_EQ(st.out_of_domain, 0);
  float lo = 1e9f, hi = 0.0f;
  int64_t zeros = 0;
  for (float z : im->depth_m) {
    if (z == 0.0f) ++zeros;
    else lo = std::min(lo, z), hi = std::max(hi, z);
  }
  EXPECT_EQ(zeros, 22199);
  EXPECT_FLOAT_EQ(lo, static_cast<float>(351.3 / (1092.5 - 839)));   // 1.386 m
  EXPECT_FLOAT_EQ(hi, static_cast<float>(351.3 / (1092.5 - 1040)));  // 6.691 m
  // A scan of the basement; with max range 10 m every reading is a hit or no data.
  DepthScanOptions o;
  o.max_range_m = 10.0;
  DepthScanStats ss;
  auto scan = DepthImageToScan(*im, cal->depth_intrinsics, o, &ss);
  ASSERT_TRUE(scan.ok());
  EXPECT_EQ(ss.beams_no_return, 0);
  EXPECT_GE(ss.beams_hit, 632 * 9 / 10);
  for (float r : scan->ranges_m)
    if (std::isfinite(r)) {
      EXPECT_TRUE(r >= 1.38f && r <= 6.69f * 1.2f) << r;  // 1/cos(28.8°) = 1.14 at the edges
    }
  std::printf("NYU: beams hit %d, no data %d\n", ss.beams_hit, ss.beams_no_data);
}

// ---------------------------------------------------------------- bad files

TEST(DepthIo, TumPngErrors) {
  const std::string missing = TempPath("missing.png");
  std::remove(missing.c_str());
  auto r = ReadTumDepthPng(missing);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kIo);
  EXPECT_NE(r.error().message.find(missing), std::string::npos);

  const std::string small = TempPath("small.png");
  ASSERT_TRUE(cv::imwrite(small, cv::Mat(240, 320, CV_16UC1, cv::Scalar(5000))));
  r = ReadTumDepthPng(small);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kInconsistent);
  EXPECT_NE(r.error().message.find(small), std::string::npos);
  EXPECT_NE(r.error().message.find("320x240"), std::string::npos);
  auto ok = ReadTumDepthPng(small, 5000.0, ImageSize{320, 240});  // the right size is fine
  ASSERT_TRUE(ok.ok());
  EXPECT_FLOAT_EQ(ok->depth_m[0], 1.0f);

  const std::string eight = TempPath("eight.png");
  ASSERT_TRUE(cv::imwrite(eight, cv::Mat(480, 640, CV_8UC1, cv::Scalar(7))));
  r = ReadTumDepthPng(eight);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kInconsistent);
  EXPECT_NE(r.error().message.find("16-bit"), std::string::npos);

  const std::string rgb = TempPath("rgb16.png");
  ASSERT_TRUE(cv::imwrite(rgb, cv::Mat(480, 640, CV_16UC3, cv::Scalar(1, 2, 3))));
  EXPECT_EQ(ReadTumDepthPng(rgb).error().kind, ErrorKind::kInconsistent);

  // A PNG whose header declares 60000 x 60000 is refused from its header, before any
  // decoding (the decoder would otherwise allocate 7 GB for it).
  {
    std::vector<uint8_t> huge = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13, 'I', 'H', 'D', 'R',
                                 0, 0, 0xea, 0x60, 0, 0, 0xea, 0x60, 16, 0, 0, 0, 0, 0, 0, 0, 0};
    const std::vector<uint8_t> iend = {0, 0, 0, 0, 'I', 'E', 'N', 'D', 0xae, 0x42, 0x60, 0x82};
    huge.insert(huge.end(), iend.begin(), iend.end());
    auto h = DecodeTumDepthPng(huge, "huge.png");
    ASSERT_FALSE(h.ok());
    EXPECT_EQ(h.error().kind, ErrorKind::kInconsistent);
    EXPECT_NE(h.error().message.find("60000x60000"), std::string::npos) << h.error().message;
  }

  const std::string garbage = TempPath("garbage.png");
  WriteBytes(garbage, {'n', 'o', 't', ' ', 'a', 'n', ' ', 'i', 'm', 'a', 'g', 'e'});
  r = ReadTumDepthPng(garbage);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kParse);
  EXPECT_NE(r.error().message.find(garbage), std::string::npos);

  // A real-looking PNG cut in half.
  const std::string full = TempPath("full.png"), cut = TempPath("cut.png");
  cv::Mat noise(480, 640, CV_16UC1);
  cv::randu(noise, 0, 60000);  // incompressible, so half the file is half the rows
  ASSERT_TRUE(cv::imwrite(full, noise));
  std::ifstream in(full, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  bytes.resize(bytes.size() / 2);
  WriteBytes(cut, bytes);
  r = ReadTumDepthPng(cut);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kParse);
  EXPECT_NE(r.error().message.find("truncated"), std::string::npos);
  ASSERT_TRUE(ReadTumDepthPng(full).ok());
  for (const auto& p : {small, eight, rgb, garbage, full, cut}) std::remove(p.c_str());
}

TEST(DepthIo, RawPgmParser) {
  // Little-endian samples: bytes 03 04 are 0x0403 = 1027.
  auto f = ParseKinectRawPgm(Pgm("P5\n# a comment\n2 1\n65535\n", {0x0403, 2047}));
  ASSERT_TRUE(f.ok()) << f.error().ToString();
  EXPECT_EQ(f->width, 2);
  EXPECT_EQ(f->height, 1);
  EXPECT_EQ(f->samples, (std::vector<uint16_t>{1027, 2047}));
  DisparityStats st;
  const DepthImage im = DisparityToDepth(*f, KinectDisparityCalibration{}, &st);
  EXPECT_FLOAT_EQ(im.depth_m[0], static_cast<float>(351.3 / (1092.5 - 1027)));
  EXPECT_EQ(im.depth_m[1], 0.0f);
  EXPECT_EQ(st.no_reading, 1);
  // d >= p2 and depths beyond max_depth are no data (d = 1092 would be 702 m).
  auto far = ParseKinectRawPgm(Pgm("P5 3 1 65535\n", {1092, 1093, 1500}));
  ASSERT_TRUE(far.ok());
  DisparityToDepth(*far, KinectDisparityCalibration{}, &st);
  EXPECT_EQ(st.out_of_domain, 3);
  EXPECT_EQ(st.no_reading, 0);

  struct Bad {
    std::vector<uint8_t> bytes;
    ErrorKind kind;
  };
  const std::vector<Bad> bad{
      {{}, ErrorKind::kParse},
      {Pgm("P2 1 1 65535\n", {5}), ErrorKind::kParse},
      {Pgm("P5 1 1 255\n", {5}), ErrorKind::kOutOfRange},         // 8-bit: not disparity
      {Pgm("P5 0 1 65535\n", {}), ErrorKind::kOutOfRange},
      {Pgm("P5 5000 1 65535\n", {}), ErrorKind::kOutOfRange},
      {Pgm("P5 1 1 99999999999\n", {5}), ErrorKind::kOutOfRange},  // no overflow
      {Pgm("P5 2 2 65535\n", {1, 2, 3}), ErrorKind::kInconsistent},  // truncated
      {Pgm("P5 1 1 65535\n", {1, 2}), ErrorKind::kInconsistent},     // trailing data
      {Pgm("P5 1 1 1000\n", {2047}), ErrorKind::kInconsistent},      // sample above maxval
      {Pgm("P5 1 1", {}), ErrorKind::kParse},
      {Pgm("P5 x 1 65535\n", {5}), ErrorKind::kParse},
      {Pgm("P51 1 65535\n", {5}), ErrorKind::kParse},
  };
  for (size_t i = 0; i < bad.size(); ++i) {
    auto r = ParseKinectRawPgm(bad[i].bytes);
    ASSERT_FALSE(r.ok()) << "case " << i;
    EXPECT_EQ(r.error().kind, bad[i].kind) << "case " << i << ": " << r.error().ToString();
  }
  // Half of the real frame: truncated, and the error names the file.
  const std::string nyu = kNyuDir + "/NYU_depth.pgm";
  if (fs::exists(nyu)) {
    std::ifstream in(nyu, std::ios::binary);
    std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    bytes.resize(bytes.size() / 2);
    const std::string cut = TempPath("cut.pgm");
    WriteBytes(cut, bytes);
    auto r = ReadKinectRawDisparityPgm(cut, KinectDisparityCalibration{});
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().kind, ErrorKind::kInconsistent);
    EXPECT_NE(r.error().message.find(cut), std::string::npos);
    EXPECT_NE(r.error().message.find("truncated"), std::string::npos);
    std::remove(cut.c_str());
  }
  EXPECT_EQ(ReadKinectRawDisparityPgm(TempPath("nothing.pgm"), {}).error().kind, ErrorKind::kIo);
}

TEST(DepthIo, TextFileErrors) {
  auto a = ParseTumAssociations("# header\n\n1 rgb/a.png 2 depth/a.png 3 0 0 0 0 0 0 1\n1 rgb/b.png 2\n", "assoc.txt");
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.error().kind, ErrorKind::kParse);
  EXPECT_EQ(a.error().message.rfind("assoc.txt:4: ", 0), 0u) << a.error().message;
  EXPECT_FALSE(ParseTumAssociations("1 r 2 d 3 0 0 0 0 0 0 2\n", "q").ok());    // not a unit quaternion
  EXPECT_FALSE(ParseTumAssociations("1 r 2 d 3 0 0 nan 0 0 0 1\n", "n").ok());  // not finite
  auto one = ParseTumAssociations("1 r 2 d 3 4 5 6 0 0 0 1", "x");  // no final newline
  ASSERT_TRUE(one.ok());
  ASSERT_EQ(one->size(), 1u);
  EXPECT_DOUBLE_EQ(one->front().tz_m, 6.0);

  // Identity rotation: the optical axis is camera z = world z (vertical): no heading.
  EXPECT_EQ(TumGroundPose(one->front()).error().kind, ErrorKind::kOutOfRange);
  // Camera z along world +y (a -90° turn about x): yaw +90°.
  TumFrame level = one->front();
  level.qx = -std::sqrt(0.5), level.qw = std::sqrt(0.5);
  auto p = TumGroundPose(level);
  ASSERT_TRUE(p.ok());
  EXPECT_NEAR(p->yaw_rad, M_PI / 2, 1e-12);

  // Only column-0 keys count: the indented ros_default block does not stand in.
  auto cam = ParseTumCameraYaml("fy: 1\ncx: 2\ncy: 3\nros_default:\n  fx: 525.0\n", "camera.yaml");
  ASSERT_FALSE(cam.ok());
  EXPECT_NE(cam.error().message.find("camera.yaml: fx missing"), std::string::npos) << cam.error().message;
  auto cam2 = ParseTumCameraYaml("fx: 500 # comment\nfy: 501\ncx: 320\ncy: 240\nimage_width: 320\n", "c");
  ASSERT_TRUE(cam2.ok()) << cam2.error().ToString();
  EXPECT_DOUBLE_EQ(cam2->intrinsics.fx_px, 500.0);
  EXPECT_EQ(cam2->size.width, 320);
  EXPECT_EQ(cam2->size.height, 480);
  EXPECT_FALSE(ParseTumCameraYaml("fx: abc\nfy: 1\ncx: 2\ncy: 3\n", "c").ok());
  EXPECT_FALSE(ParseTumCameraYaml("fx: -5\nfy: 1\ncx: 2\ncy: 3\n", "c").ok());
  EXPECT_FALSE(ParseKinectCalibrationYaml("depth_param1: 351.3\n", "k").ok());
  EXPECT_FALSE(ParseKinectCalibrationYaml("depth_param1: 351.3\ndepth_param2: 1092.5\n", "k").ok());  // no depth_camera
  EXPECT_EQ(ReadTumCameraYaml(TempPath("none.yaml")).error().kind, ErrorKind::kIo);
}

}  // namespace
}  // namespace tessera
