#include "components/TelemetricModel.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "components/DiracModel.h"

namespace tessera {
namespace {

TelemetricModel Make(TelemetricModelOptions o) {
  auto m = TelemetricModel::Create(std::move(o));
  EXPECT_TRUE(m.ok()) << (m.ok() ? "" : m.error().message);
  return std::move(m).value();
}

std::vector<Reading> AllReadings(int n) {
  std::vector<Reading> z;
  for (int c = 1; c <= n; ++c) z.push_back(Reading::AtCell(c));
  z.push_back(Reading::NoImpact());
  return z;
}

int ArgMax(const std::vector<double>& v) {
  return static_cast<int>(std::max_element(v.begin(), v.end()) - v.begin()) + 1;  // 1-based cell
}

// Reproducible N(0, 1) draws: mt19937_64's sequence is fixed by the standard, unlike
// std::normal_distribution's algorithm, so the test sees the same readings everywhere.
struct Normal {
  std::mt19937_64 g{20240611};
  double operator()() {
    const double a = (static_cast<double>(g() >> 11) + 0.5) * 0x1p-53;
    const double b = static_cast<double>(g() >> 11) * 0x1p-53;
    return std::sqrt(-2.0 * std::log(a)) * std::cos(6.283185307179586 * b);
  }
};

TelemetricModelOptions Opts(ElementaryModel e, double sigma_cells, double u, double p_on, int n) {
  TelemetricModelOptions o;
  o.elementary = e;
  o.sigma_m = sigma_cells * o.cell_m;
  o.prior_empty = u;
  o.p_on = p_on;
  o.cells = n;
  return o;
}

TEST(TelemetricModel, EachDistributionOverReadingsSumsToOne) {
  const int n = 60;  // most models; the long one sets its own
  std::vector<TelemetricModelOptions> models;
  for (double u : {0.5, 0.9, 0.999}) {
    for (double p_on : {1.0, 0.9}) {
      models.push_back(Opts(ElementaryModel::kDirac, 0, u, p_on, n));
      models.push_back(Opts(ElementaryModel::kGaussian, 2.0, u, p_on, n));
      models.push_back(Opts(ElementaryModel::kShortReflection, 2.0, u, p_on, n));
      // Wide enough that cell 1 and "no impact" both get a lot of folded-in mass.
      models.push_back(Opts(ElementaryModel::kShortReflection, 15.0, u, p_on, n));
      TelemetricModelOptions t = Opts(ElementaryModel::kGaussian, 1.0, u, p_on, n);
      t.sigma_table_m = {{0.5, 0.02}, {2.0, 0.3}};  // σ growing with range
      models.push_back(t);
      models.push_back(Opts(ElementaryModel::kShortReflection, 1.0, u, p_on, 300));  // two "no impact" k-ranges
    }
  }
  for (const auto& o : models) {
    const int n = o.cells;
    const TelemetricModel m = Make(o);
    std::vector<double> occ_sum(n, 0.0), emp_sum(n, 0.0), p_occ, p_emp;
    for (Reading z : AllReadings(n)) {
      m.evaluateProbabilities(z, p_occ, p_emp);
      for (int x = 0; x < n; ++x) {
        occ_sum[static_cast<size_t>(x)] += p_occ[static_cast<size_t>(x)];
        emp_sum[static_cast<size_t>(x)] += p_emp[static_cast<size_t>(x)];
      }
    }
    for (int x : {1, n / 2, n}) {
      // 1e-12: 61 readings, each a chain of ~W log-adds and one exp at a few ulps
      // apiece, so the sum is exact to ~1e-14; a missing term would cost >= 1e-7.
      EXPECT_NEAR(occ_sum[static_cast<size_t>(x - 1)], 1.0, 1e-12)
          << ToString(o.elementary) << " u=" << o.prior_empty << " p_on=" << o.p_on << " x=" << x;
      EXPECT_NEAR(emp_sum[static_cast<size_t>(x - 1)], 1.0, 1e-12)
          << ToString(o.elementary) << " u=" << o.prior_empty << " p_on=" << o.p_on << " x=" << x;
    }
  }
}

TEST(TelemetricModel, ElementaryGaussianSumsToOneOverReadings) {
  for (ElementaryModel e : {ElementaryModel::kGaussian, ElementaryModel::kShortReflection}) {
    const TelemetricModel m = Make(Opts(e, 3.0, 0.9, 1.0, 30));
    for (int k : {1, 15, 30}) {
      double s = 0.0;
      for (Reading z : AllReadings(30)) s += std::exp(m.logElementary(k, z));
      EXPECT_NEAR(s, 1.0, 1e-14);  // 31 masses, each a few ulps; they partition the line
    }
  }
}

// eq. 4 and 6 summed over every k in plain double, with P_k from a textbook Φ: an
// independent check of the window, the prefix/suffix sums and the special readings.
TEST(TelemetricModel, MatchesBruteForceSums) {
  const double u = 0.9;
  auto phi = [](double t) { return 0.5 * std::erfc(-t / std::sqrt(2.0)); };
  struct Case {
    ElementaryModel e;
    int n;
    bool table;
    std::vector<int> readings;  // n + 1: no impact
  };
  const std::vector<Case> cases = {
      {ElementaryModel::kGaussian, 40, true, {}},
      {ElementaryModel::kShortReflection, 40, true, {}},
      // σ = 1 cell on 300 cells: "no impact" gets two k-ranges (k <= 41 and k >= 260).
      {ElementaryModel::kShortReflection, 300, false, {1, 2, 150, 299, 300, 301}},
      {ElementaryModel::kGaussian, 300, false, {1, 150, 300, 301}},
  };
  for (const Case& cs : cases) {
    const int n = cs.n;
    for (double p_on : {1.0, 0.9}) {
      TelemetricModelOptions o = Opts(cs.e, 1.0, u, p_on, n);
      if (cs.table) o.sigma_table_m = {{0.2, 0.03}, {1.5, 0.2}};  // 0.6 to 4 cells, clamped beyond
      const TelemetricModel m = Make(o);
      auto sigma_cells = [&](int k) {
        if (!cs.table) return 1.0;
        const double r = (k - 0.5) * o.cell_m;
        const double s = r <= 0.2 ? 0.03 : (r >= 1.5 ? 0.2 : 0.03 + (r - 0.2) / 1.3 * 0.17);
        return s / o.cell_m;
      };
      auto pk = [&](int k, int z) {  // z = n + 1: no impact
        const double c = k - 0.5, s = sigma_cells(k);
        const bool sr = cs.e == ElementaryModel::kShortReflection;
        if (z == n + 1) return 1.0 - phi((n - c) / s) + (sr ? phi(-c / s) : 0.0);
        if (z == 1) return phi((1 - c) / s) - (sr ? phi(-c / s) : 0.0);
        return phi((z - c) / s) - phi((z - 1 - c) / s);
      };
      std::vector<int> readings = cs.readings;
      if (readings.empty())
        for (int z = 1; z <= n + 1; ++z) readings.push_back(z);
      std::vector<double> p_occ, p_emp;
      for (int z : readings) {
        m.evaluateProbabilities(z == n + 1 ? Reading::NoImpact() : Reading::AtCell(z), p_occ, p_emp);
        for (int x = 1; x <= n; ++x) {
          double occ = 0.0, emp = 0.0;
          for (int k = 1; k < x; ++k) occ += std::pow(u, k - 1) * (1 - u) * pk(k, z);
          emp = occ;
          occ += std::pow(u, x - 1) * pk(x, z);
          for (int k = x + 1; k <= n; ++k) emp += std::pow(u, k - 2) * (1 - u) * pk(k, z);
          if (z == n + 1) emp += std::pow(u, n - 1);
          occ = p_on * occ + (1 - p_on) / (n + 1);
          emp = p_on * emp + (1 - p_on) / (n + 1);
          // 1e-14 absolute: both are sums of <= 300 terms <= 1 rounded at ~1e-16, and the
          // textbook Φ difference loses ~1e-16 absolute in the right tail.
          EXPECT_NEAR(p_occ[static_cast<size_t>(x - 1)], occ, 1e-14) << "n=" << n << " z=" << z << " x=" << x;
          EXPECT_NEAR(p_emp[static_cast<size_t>(x - 1)], emp, 1e-14) << "n=" << n << " z=" << z << " x=" << x;
        }
      }
    }
  }
}

void ExpectRelNear(double got, double want, const char* what) {
  // 1e-9 relative: both are ~5 log/exp operations in double on the same values, so
  // they agree to ~1e-15; a wrong power of u would be off by >= 1e-3 relative.
  EXPECT_LE(std::abs(got - want), 1e-9 * std::abs(want)) << what << ": " << got << " vs " << want;
}

TEST(TelemetricModel, DiracGeneralFormulaEqualsClosedForm) {
  const int n = 1639;
  for (double u : {0.5, 0.9, 0.999}) {
    for (double p_on : {0.6, 0.95}) {
      const TelemetricModel m = Make(Opts(ElementaryModel::kDirac, 0, u, p_on, n));
      std::vector<double> lo;
      for (int z : {1, 2, 100, 1000, n}) {
        m.evaluate(Reading::AtCell(z), lo);
        const DiracBeamValues d = DiracLogOdds(z, n, u, p_on);
        for (int x = 1; x < z; ++x) ExpectRelNear(lo[static_cast<size_t>(x - 1)], d.log_odds_before_hit, "before");
        ExpectRelNear(lo[static_cast<size_t>(z - 1)], d.log_odds_at_hit, "at hit");
        for (int x = z + 1; x <= n; ++x) EXPECT_EQ(lo[static_cast<size_t>(x - 1)], 0.0);  // identical sums
      }
      m.evaluate(Reading::NoImpact(), lo);
      for (double v : lo) ExpectRelNear(v, DiracNoImpactLogOdds(n, u, p_on), "no impact");
    }
  }
}

TEST(TelemetricModel, HalfPriorWithoutErrorsGivesHalfOneZero) {
  const int n = 50, z = 20;
  const TelemetricModel m = Make(Opts(ElementaryModel::kDirac, 0, 0.5, 1.0, n));
  std::vector<double> lo;
  m.evaluate(Reading::AtCell(z), lo);
  // Posterior with prior odds (1-u)/u = 1; exact: the log-odds are 0 or ±inf.
  auto posterior = [](double l) { return 1.0 / (1.0 + std::exp(-l)); };
  for (int x = 1; x <= n; ++x) {
    const double p = posterior(lo[static_cast<size_t>(x - 1)]);
    const double want = x < z ? 0.0 : (x == z ? 1.0 : 0.5);
    EXPECT_EQ(p, want) << x;
  }
}

TEST(TelemetricModel, NarrowGaussianEqualsDirac) {
  const int n = 300;
  struct Case {
    double sigma_cells, p_on;
  };
  // σ = 0.002 cell: the nearest edge is 250σ away, every leaked mass underflows to 0,
  // so even without the error model (infinite log-odds) the two agree exactly.
  // σ = 0.05 cell: the edge is 10σ away, the leak Φ(-10) ≈ 8e-24 changes a log-odds by
  // ~1e-20 relative once the error floor is there; 1e-12 is far above that and far
  // below any modelling difference. Without the floor that leak turns Dirac's ±inf into
  // finite values of the same sign, |l| > 40 (checked separately).
  for (ElementaryModel e : {ElementaryModel::kGaussian, ElementaryModel::kShortReflection}) {
    for (Case c : {Case{0.002, 1.0}, Case{0.002, 0.95}, Case{0.05, 0.95}, Case{0.05, 1.0}}) {
      const TelemetricModel g = Make(Opts(e, c.sigma_cells, 0.999, c.p_on, n));
      const TelemetricModel d = Make(Opts(ElementaryModel::kDirac, 0, 0.999, c.p_on, n));
      std::vector<double> lg, ld;
      for (Reading z : {Reading::AtCell(1), Reading::AtCell(2), Reading::AtCell(150), Reading::AtCell(n),
                        Reading::NoImpact()}) {
        g.evaluate(z, lg);
        d.evaluate(z, ld);
        for (int x = 0; x < n; ++x) {
          const double a = lg[static_cast<size_t>(x)], b = ld[static_cast<size_t>(x)];
          if (std::isinf(b) && c.sigma_cells > 0.01) {
            EXPECT_GT(a * (b > 0 ? 1 : -1), 40.0) << x;
          } else if (std::isinf(b)) {
            EXPECT_EQ(a, b) << x;
          } else {
            EXPECT_LE(std::abs(a - b), 1e-12 * std::max(1.0, std::abs(b))) << x;
          }
        }
      }
    }
  }
}

// §II-F: with a high prior of emptiness and the error model, the update before the
// hit and at the hit hardly depends on the measured distance, so constant l_emp/l_occ
// models are justified. Quantified over the whole LMS-291 beam (N = 1639, 82 m).
TEST(TelemetricModel, TheoremUpdateNearlyIndependentOfDistance) {
  struct Spread {
    double before_min = INFINITY, before_max = -INFINITY, hit_min = INFINITY, hit_max = -INFINITY;
    double post_before_min = 1, post_before_max = 0, post_hit_min = 1, post_hit_max = 0;
  };
  auto spread = [](double u) {
    const TelemetricModel m = Make(Opts(ElementaryModel::kDirac, 0, u, 0.95, 1639));
    const double prior = std::log((1 - u) / u);
    auto post = [&](double l) { return 1.0 / (1.0 + std::exp(-(prior + l))); };
    Spread s;
    std::vector<double> lo;
    for (int z = 2; z <= 1639; ++z) {
      m.evaluate(Reading::AtCell(z), lo);
      const double b = lo[0], h = lo[static_cast<size_t>(z - 1)];
      s.before_min = std::min(s.before_min, b), s.before_max = std::max(s.before_max, b);
      s.hit_min = std::min(s.hit_min, h), s.hit_max = std::max(s.hit_max, h);
      s.post_before_min = std::min(s.post_before_min, post(b));
      s.post_before_max = std::max(s.post_before_max, post(b));
      s.post_hit_min = std::min(s.post_hit_min, post(h)), s.post_hit_max = std::max(s.post_hit_max, post(h));
    }
    return s;
  };
  const Spread high = spread(0.999);
  // Measured: before the hit l in [-3.471, -1.954], posterior in [3.1e-5, 1.42e-4];
  // at the hit l in [8.708, 10.346], posterior in [0.858, 0.969]. Bounds leave ~5%.
  EXPECT_LT(high.before_max, -1.9);
  EXPECT_GT(high.before_min, -3.6);
  EXPECT_LT(high.post_before_max - high.post_before_min, 1.5e-4);  // "empty" at any distance
  EXPECT_GT(high.hit_min, 8.6);
  EXPECT_LT(high.hit_max, 10.4);
  EXPECT_LT(high.post_hit_max - high.post_hit_min, 0.12);  // "occupied" at any distance
  // Contrast, u = 0.9: far readings say nothing (l -> 0), so the update depends on z
  // completely: posterior before the hit spans [~0, 0.1], at the hit [0.1, ~1].
  const Spread low = spread(0.9);
  EXPECT_GT(low.post_before_max - low.post_before_min, 0.09);
  EXPECT_GT(low.post_hit_max - low.post_hit_min, 0.85);
  EXPECT_GT(low.before_max, -1e-6);
}

// Fig. 3-4: a single Gaussian-modelled reading peaks at its cell; a noisy sensor
// modelled as Dirac puts the summed occupancy peak behind the obstacle, while the
// same readings modelled with their σ peak at it.
TEST(TelemetricModel, FigureShapes) {
  const int n = 200, obstacle = 100;
  const double sigma_cells = 5.0;
  const TelemetricModel gauss = Make(Opts(ElementaryModel::kGaussian, sigma_cells, 0.999, 0.95, n));
  const TelemetricModel dirac = Make(Opts(ElementaryModel::kDirac, 0, 0.999, 0.95, n));
  std::vector<double> lo;
  for (int z : {20, obstacle, 180}) {
    gauss.evaluate(Reading::AtCell(z), lo);
    EXPECT_EQ(ArgMax(lo), z);
  }
  Normal normal;
  std::vector<double> sum_gauss(n, 0.0), sum_dirac(n, 0.0);
  for (int i = 0; i < 1000; ++i) {
    // True surface at the centre of the obstacle's cell, Gaussian noise of 5 cells.
    const double r = obstacle - 0.5 + sigma_cells * normal();
    const Reading z = Reading::AtCell(std::clamp(static_cast<int>(std::ceil(r)), 1, n));
    gauss.evaluate(z, lo);
    for (int x = 0; x < n; ++x) sum_gauss[static_cast<size_t>(x)] += lo[static_cast<size_t>(x)];
    dirac.evaluate(z, lo);
    for (int x = 0; x < n; ++x) sum_dirac[static_cast<size_t>(x)] += lo[static_cast<size_t>(x)];
  }
  // Expected shapes (readings weighted by their exact probabilities P_obstacle(z)
  // instead of sampled): Gaussian-modelled peak at 100, Dirac-modelled at 104, where
  // few readings fall beyond the cell so little l_emp cancels the hits.
  std::vector<double> exp_gauss(n, 0.0), exp_dirac(n, 0.0);
  for (int c = 1; c <= n; ++c) {
    const double w = std::exp(gauss.logElementary(obstacle, Reading::AtCell(c)));
    gauss.evaluate(Reading::AtCell(c), lo);
    for (int x = 0; x < n; ++x) exp_gauss[static_cast<size_t>(x)] += w * lo[static_cast<size_t>(x)];
    dirac.evaluate(Reading::AtCell(c), lo);
    for (int x = 0; x < n; ++x) exp_dirac[static_cast<size_t>(x)] += w * lo[static_cast<size_t>(x)];
  }
  EXPECT_EQ(ArgMax(exp_gauss), obstacle);
  EXPECT_EQ(ArgMax(exp_dirac), obstacle + 4);
  // Sampled: with 1000 readings the sample mean is within 5/sqrt(1000) ≈ 0.16 cell of
  // the truth, so ±1 cell holds for the matched model. The Dirac sum is flat near its
  // peak (at 102 it is 70% of the peak value), so sampling moves its argmax: over ten
  // seeds it fell in 102..106, hence "> obstacle + 1", not "== obstacle + 4".
  EXPECT_LE(std::abs(ArgMax(sum_gauss) - obstacle), 1);
  EXPECT_GT(ArgMax(sum_dirac), obstacle + 1);
}

TEST(TelemetricModel, LongBeamsStayFinite) {
  const int n = 4000;
  for (double u : {0.999, 0.5}) {
    for (ElementaryModel e : {ElementaryModel::kDirac, ElementaryModel::kGaussian, ElementaryModel::kShortReflection}) {
      for (double sigma_cells : {0.54, 20.0}) {
        const TelemetricModel m = Make(Opts(e, sigma_cells, u, 0.95, n));
        std::vector<double> lo;
        for (Reading z : {Reading::AtCell(1), Reading::AtCell(2), Reading::AtCell(2000), Reading::AtCell(n - 1),
                          Reading::AtCell(n), Reading::NoImpact()}) {
          m.evaluate(z, lo);
          ASSERT_EQ(lo.size(), static_cast<size_t>(n));
          for (double v : lo) ASSERT_TRUE(std::isfinite(v)) << ToString(e) << " u=" << u << " z=" << z.cell;
        }
      }
      // Without the error model infinities are legitimate, NaN never is.
      const TelemetricModel m = Make(Opts(e, 0.54, u, 1.0, n));
      std::vector<double> lo;
      for (Reading z : {Reading::AtCell(1), Reading::AtCell(n), Reading::NoImpact()}) {
        m.evaluate(z, lo);
        for (double v : lo) ASSERT_FALSE(std::isnan(v));
      }
    }
  }
}

TEST(TelemetricModel, SigmaTableConstantEqualsConstantSigma) {
  TelemetricModelOptions a = Opts(ElementaryModel::kGaussian, 2.0, 0.99, 0.95, 100);
  TelemetricModelOptions b = a;
  b.sigma_m = 1.0;  // ignored once a table is given
  b.sigma_table_m = {{1.0, a.sigma_m}, {3.0, a.sigma_m}};
  std::vector<double> la, lb;
  Make(a).evaluate(Reading::AtCell(40), la);
  Make(b).evaluate(Reading::AtCell(40), lb);
  EXPECT_EQ(la, lb);  // same σ everywhere: same operations, same bits
}

TEST(TelemetricModel, ReadingFromRange) {
  const TelemetricModel m = Make(TelemetricModelOptions{});  // 5 cm, 1639 cells
  auto cell = [&](double r) { return m.readingFromRange(r).value().cell; };
  EXPECT_EQ(cell(0.0), 1);
  EXPECT_EQ(cell(0.05), 1);
  EXPECT_EQ(cell(0.0501), 2);
  EXPECT_EQ(cell(0.35), 7);
  EXPECT_EQ(cell(3 * 0.05), 3);  // 0.15000000000000002 / 0.05 > 3 in double: the 1e-9 slack
  EXPECT_EQ(cell(1639 * 0.05), 1639);
  EXPECT_TRUE(m.readingFromRange(81.951).value().noImpact());
  EXPECT_TRUE(m.readingFromRange(INFINITY).value().noImpact());
  EXPECT_FALSE(m.readingFromRange(-0.01).ok());
  EXPECT_FALSE(m.readingFromRange(NAN).ok());
}

TEST(TelemetricModel, OptionsValidation) {
  EXPECT_TRUE(TelemetricModelOptions{}.validate().ok());
  auto bad = [](auto edit) {
    TelemetricModelOptions o;
    o.elementary = ElementaryModel::kGaussian;
    edit(o);
    return !o.validate().ok() && !TelemetricModel::Create(o).ok();
  };
  EXPECT_TRUE(bad([](auto& o) { o.prior_empty = 0.0; }));
  EXPECT_TRUE(bad([](auto& o) { o.prior_empty = 1.0; }));
  EXPECT_TRUE(bad([](auto& o) { o.prior_empty = NAN; }));
  EXPECT_TRUE(bad([](auto& o) { o.p_on = -0.1; }));
  EXPECT_TRUE(bad([](auto& o) { o.p_on = 1.1; }));
  EXPECT_TRUE(bad([](auto& o) { o.cell_m = 0.0; }));
  EXPECT_TRUE(bad([](auto& o) { o.cell_m = NAN; }));
  EXPECT_TRUE(bad([](auto& o) { o.cells = 0; }));
  EXPECT_TRUE(bad([](auto& o) { o.cells = 2000000; }));
  EXPECT_TRUE(bad([](auto& o) { o.sigma_m = 0.0; }));
  EXPECT_TRUE(bad([](auto& o) { o.sigma_m = -1.0; }));
  EXPECT_TRUE(bad([](auto& o) { o.sigma_m = INFINITY; }));
  EXPECT_TRUE(bad([](auto& o) { o.sigma_table_m = {{1.0, 0.1}, {1.0, 0.2}}; }));
  EXPECT_TRUE(bad([](auto& o) { o.sigma_table_m = {{1.0, 0.0}}; }));
  EXPECT_TRUE(bad([](auto& o) { o.sigma_table_m = {{-1.0, 0.1}}; }));
  EXPECT_TRUE(bad([](auto& o) { o.elementary = static_cast<ElementaryModel>(7); }));
  // σ = 0 means nothing to a Dirac model; a table can stand in for sigma_m.
  TelemetricModelOptions dirac;
  dirac.sigma_m = 0.0;
  EXPECT_TRUE(dirac.validate().ok());
  TelemetricModelOptions table;
  table.elementary = ElementaryModel::kGaussian;
  table.sigma_m = 0.0;
  table.sigma_table_m = {{0.0, 0.02}};
  EXPECT_TRUE(table.validate().ok());
  EXPECT_EQ(ParseElementaryModel("short-reflection").value(), ElementaryModel::kShortReflection);
  EXPECT_FALSE(ParseElementaryModel("Dirac").ok());
}

}  // namespace
}  // namespace tessera
