#include "components/TelemetricScanModel.h"

#include <gtest/gtest.h>

namespace tessera {
namespace {

LaserScan Scan() {
  LaserScan s;
  s.geometry = {-0.5, 0.25, 5, 0.25};
  s.ranges_m = {1.0f, 2.5f, 1.0f, NAN, 10.0f};  // two equal readings, one invalid, one no return
  s.max_range_m = 10.0;
  return s;
}

TelemetricModelOptions Gaussian() {
  TelemetricModelOptions o;
  o.elementary = ElementaryModel::kGaussian;
  o.sigma_m = 0.1;
  o.cell_m = 0.05;
  o.cells = 200;  // 10 m
  return o;
}

TEST(TelemetricScanModel, EachBeamIsTheGeneralModelOfItsReading) {
  auto m = TelemetricScanModel::Create(Gaussian(), NoReturnPolicy::kDiscard);
  ASSERT_TRUE(m.ok()) << m.error().ToString();
  ModelBuildStats st;
  auto pm = m->build(Scan(), &st);
  ASSERT_TRUE(pm.ok()) << pm.error().ToString();
  auto direct = TelemetricModel::Create(Gaussian());
  ASSERT_TRUE(direct.ok());
  std::vector<double> expect;
  direct->evaluate(*direct->readingFromRange(2.5), expect);
  for (int i = 0; i < 200; ++i) EXPECT_FLOAT_EQ(pm->at(1, i), static_cast<float>(expect[static_cast<size_t>(i)]));
  for (int i = 0; i < 200; ++i) EXPECT_EQ(pm->at(0, i), pm->at(2, i));  // same reading, same beam
  EXPECT_EQ(pm->extent(3), 0);  // NaN: dropped
  EXPECT_EQ(pm->extent(4), 0);  // no return, discarded
  EXPECT_EQ(st.beams_hit, 3);
  EXPECT_EQ(st.beams_invalid, 1);
  EXPECT_EQ(st.beams_no_return, 1);
  EXPECT_EQ(m->cachedBeams(), 2u);  // 1.0 m once, 2.5 m once
}

TEST(TelemetricScanModel, DiracElementaryEqualsTheClosedForm) {
  TelemetricModelOptions o;
  o.elementary = ElementaryModel::kDirac;
  o.cell_m = 0.05;
  o.cells = 200;
  auto m = TelemetricScanModel::Create(o, NoReturnPolicy::kNoImpact);
  ASSERT_TRUE(m.ok());
  LaserScan s = Scan();
  s.ranges_m[3] = 3.3f;
  auto a = m->build(s);
  DiracModelOptions d;
  d.range_cell_m = 0.05;
  d.no_return = NoReturnPolicy::kNoImpact;
  auto b = BuildDiracModel(s, d);
  ASSERT_TRUE(a.ok() && b.ok());
  for (int beam = 0; beam < 5; ++beam)
    for (int i = 0; i < 200; ++i)
      // Both are double-precision evaluations of eq. 7-8 rounded to float.
      EXPECT_NEAR(a->at(beam, i), b->at(beam, i), 1e-5 * std::max(1.0f, std::abs(b->at(beam, i))))
          << "beam " << beam << " cell " << i;
}

TEST(TelemetricScanModel, RejectsInconsistentScans) {
  auto m = TelemetricScanModel::Create(Gaussian(), NoReturnPolicy::kDiscard);
  ASSERT_TRUE(m.ok());
  LaserScan s = Scan();
  s.ranges_m.pop_back();
  EXPECT_EQ(m->build(s).error().kind, ErrorKind::kInconsistent);
  s = Scan();
  s.max_range_m = 50.0;  // beyond the model's 10 m
  EXPECT_EQ(m->build(s).error().kind, ErrorKind::kOutOfRange);
}

}  // namespace
}  // namespace tessera
