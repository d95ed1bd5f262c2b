// DepthScanner (components/DepthScan.h): synthetic depth images with exact answers.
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

}  // namespace
}  // namespace tessera
