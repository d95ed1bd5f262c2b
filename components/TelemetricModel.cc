#include "components/TelemetricModel.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>

#include "core/Check.h"
#include "core/LogOdds.h"

namespace tessera {

namespace {

constexpr double kNegInf = -INFINITY;

// Half-width of the k-window in σ. Φ(-t) = erfc(t/√2)/2 < 1e-347 at t = 40, below the
// smallest subnormal double (4.9e-324), so every P_k(z) computed in double outside
// ±40σ is exactly 0: the window drops no term that a full sum over k would have kept,
// even with p_on = 1 where tiny terms decide the log-odds. (Erfc already returns 0
// past t ≈ 38.5; 40 leaves margin for the cell's width.)
constexpr double kWindowSigmas = 40.0;


// Mass of N(0, 1) on [alpha, beta] (alpha < beta, either may be infinite), accurate in
// the tails: the erfc of the far side when both ends are on one side of the mean
// (no cancellation against 1), erf when the interval straddles it (erf is accurate
// near 0 and both halves add).
double StdNormalMass(double alpha, double beta) {
  constexpr double kInvSqrt2 = 0.70710678118654752440;
  if (alpha >= 0.0) return 0.5 * (std::erfc(alpha * kInvSqrt2) - std::erfc(beta * kInvSqrt2));
  if (beta <= 0.0) return 0.5 * (std::erfc(-beta * kInvSqrt2) - std::erfc(-alpha * kInvSqrt2));
  return 0.5 * (std::erf(beta * kInvSqrt2) - std::erf(alpha * kInvSqrt2));
}

}  // namespace

const char* ToString(ElementaryModel model) {
  switch (model) {
    case ElementaryModel::kDirac: return "dirac";
    case ElementaryModel::kGaussian: return "gaussian";
    case ElementaryModel::kShortReflection: return "short-reflection";
  }
  return "?";
}

Expected<ElementaryModel> ParseElementaryModel(std::string_view name) {
  if (name == "dirac") return ElementaryModel::kDirac;
  if (name == "gaussian") return ElementaryModel::kGaussian;
  if (name == "short-reflection") return ElementaryModel::kShortReflection;
  return MakeError(ErrorKind::kInvalidArgument,
                   "unknown elementary model '" + std::string(name) + "' (dirac, gaussian, short-reflection)");
}

Status TelemetricModelOptions::validate() const {
  if (elementary != ElementaryModel::kDirac && elementary != ElementaryModel::kGaussian &&
      elementary != ElementaryModel::kShortReflection)
    return MakeError(ErrorKind::kInvalidArgument, "unknown elementary model");
  if (!(prior_empty > 0.0 && prior_empty < 1.0))
    return MakeError(ErrorKind::kInvalidArgument, "prior_empty must be in ]0, 1[");
  if (!(p_on >= 0.0 && p_on <= 1.0)) return MakeError(ErrorKind::kInvalidArgument, "p_on must be in [0, 1]");
  // Same bounds as DiracModelOptions::range_cell_m, so the two models accept the same grids.
  if (!(cell_m >= 1e-3 && cell_m <= 10.0))
    return MakeError(ErrorKind::kInvalidArgument, "cell_m must be in [0.001, 10] m");
  // The cap keeps the precomputed per-cell tables (a few vectors of N) small.
  if (!(cells >= 1 && cells <= 1000000))
    return MakeError(ErrorKind::kInvalidArgument, "cells must be in [1, 1000000]");
  if (!(std::isfinite(sigma_m) && sigma_m >= 0.0))
    return MakeError(ErrorKind::kInvalidArgument, "sigma_m must be finite and >= 0");
  const bool gaussian = elementary != ElementaryModel::kDirac;
  if (gaussian && sigma_table_m.empty() && !(sigma_m > 0.0))
    return MakeError(ErrorKind::kInvalidArgument, "sigma_m must be > 0 for a Gaussian elementary model");
  for (size_t i = 0; i < sigma_table_m.size(); ++i) {
    const auto& [r, s] = sigma_table_m[i];
    if (!(std::isfinite(r) && r >= 0.0))
      return MakeError(ErrorKind::kInvalidArgument, "sigma_table_m: ranges must be finite and >= 0");
    if (!(std::isfinite(s) && s > 0.0))
      return MakeError(ErrorKind::kInvalidArgument, "sigma_table_m: sigmas must be finite and > 0");
    if (i > 0 && !(r > sigma_table_m[i - 1].first))
      return MakeError(ErrorKind::kInvalidArgument, "sigma_table_m: ranges must be strictly increasing");
  }
  return OkStatus();
}

namespace {
// σ at a range: the table interpolated linearly and clamped at its ends, else constant.
double SigmaAt(const TelemetricModelOptions& o, double range_m) {
  const auto& t = o.sigma_table_m;
  if (t.empty()) return o.sigma_m;
  if (range_m <= t.front().first) return t.front().second;
  if (range_m >= t.back().first) return t.back().second;
  const auto hi = std::upper_bound(t.begin(), t.end(), range_m,
                                   [](double r, const std::pair<double, double>& row) { return r < row.first; });
  const auto lo = hi - 1;
  const double w = (range_m - lo->first) / (hi->first - lo->first);
  return lo->second + w * (hi->second - lo->second);
}
}  // namespace

Expected<TelemetricModel> TelemetricModel::Create(TelemetricModelOptions options) {
  if (auto s = options.validate(); !s) return s.error();
  TelemetricModel m(std::move(options));
  const TelemetricModelOptions& o = m.options_;
  const int n = o.cells;
  m.log_u_ = std::log(o.prior_empty);
  m.log_1mu_ = std::log1p(-o.prior_empty);
  m.log_pon_ = LogOrNegInf(o.p_on);
  // log1p keeps (1 - p_on) exact-ish when p_on is within a few ulps of 1.
  m.log_err_ = std::log1p(-o.p_on) - std::log(static_cast<double>(n) + 1.0);

  // Reading index r: 1..N cells, N + 1 no impact. Index 0 unused.
  m.k_first_.assign(static_cast<size_t>(n) + 2, n + 1);
  m.k_last_.assign(static_cast<size_t>(n) + 2, n);  // k_first > k_last: empty window
  if (o.elementary == ElementaryModel::kDirac) {
    for (int r = 1; r <= n; ++r) m.k_first_[static_cast<size_t>(r)] = m.k_last_[static_cast<size_t>(r)] = r;
    return m;  // no k can read "no impact": its window stays empty
  }

  // Per k: the cells z whose interval [z-1, z] meets [c - 40σ, c + 40σ], c = k - 0.5.
  m.inv_sigma_.resize(static_cast<size_t>(n));
  std::vector<int> z_lo(static_cast<size_t>(n) + 1), z_hi(static_cast<size_t>(n) + 1);
  // "No impact" ranges: high (mass beyond N), low (short reflection: mass below 0).
  int hi_first = n + 1, hi_last = 0, lo_first = n + 1, lo_last = 0;
  const bool short_reflection = o.elementary == ElementaryModel::kShortReflection;
  for (int k = 1; k <= n; ++k) {
    const double c = k - 0.5;
    const double sigma_cells = SigmaAt(o, c * o.cell_m) / o.cell_m;
    m.inv_sigma_[static_cast<size_t>(k - 1)] = 1.0 / sigma_cells;
    const double reach = kWindowSigmas * sigma_cells;  // may be +inf for absurd σ: clamped below
    // Clamping in double before the cast keeps huge reaches defined behaviour.
    z_lo[static_cast<size_t>(k)] = static_cast<int>(std::clamp(std::ceil(c - reach), 1.0, double(n)));
    z_hi[static_cast<size_t>(k)] = static_cast<int>(std::clamp(std::floor(c + reach) + 1.0, 1.0, double(n)));
    // No impact covers [N, inf[ (and ]-inf, 0] for short reflections).
    if (c + reach >= n) hi_first = std::min(hi_first, k), hi_last = std::max(hi_last, k);
    if (short_reflection && c - reach <= 0.0) lo_first = std::min(lo_first, k), lo_last = std::max(lo_last, k);
  }
  // The window of reading z is [min k with z_hi_k >= z, max k with z_lo_k <= z]: a superset
  // of the k that reach z (exact when z_lo_k, z_hi_k grow with k, i.e. σ grows by less
  // than 1/40 cell per cell), found in O(N) with running extrema, not O(N·W) marking.
  {
    int k = 1, running_hi = z_hi[1];
    for (int z = 1; z <= n; ++z) {
      while (running_hi < z) running_hi = std::max(running_hi, z_hi[static_cast<size_t>(++k)]);
      m.k_first_[static_cast<size_t>(z)] = k;
    }
    k = n;
    int running_lo = z_lo[static_cast<size_t>(n)];
    for (int z = n; z >= 1; --z) {
      while (running_lo > z) running_lo = std::min(running_lo, z_lo[static_cast<size_t>(--k)]);
      m.k_last_[static_cast<size_t>(z)] = k;
    }
  }
  if (lo_first <= lo_last && hi_first <= hi_last && lo_last + 1 >= hi_first) {
    hi_first = std::min(hi_first, lo_first), hi_last = std::max(hi_last, lo_last);  // they meet: one range
    lo_first = n + 1, lo_last = 0;
  }
  m.k_first_[static_cast<size_t>(n) + 1] = hi_first;
  m.k_last_[static_cast<size_t>(n) + 1] = hi_last;
  m.ni_low_first_ = lo_first;
  m.ni_low_last_ = lo_last;
  return m;
}

Expected<Reading> TelemetricModel::readingFromRange(double range_m) const {
  if (std::isnan(range_m) || range_m < 0.0)
    return MakeError(ErrorKind::kInvalidArgument, "a range must be >= 0 (got " + std::to_string(range_m) + ")");
  const double cell = std::ceil(range_m / options_.cell_m - 1e-9);
  if (!(cell <= options_.cells)) return Reading::NoImpact();  // also +inf
  return Reading::AtCell(std::max(1, static_cast<int>(cell)));
}

int TelemetricModel::readingIndex(Reading z) const {
  if (z.noImpact()) return options_.cells + 1;
  TESSERA_CHECK(z.cell >= 1 && z.cell <= options_.cells);
  return z.cell;
}

double TelemetricModel::logElementary(int k, Reading z) const {
  const int n = options_.cells;
  TESSERA_CHECK(k >= 1 && k <= n);
  const int r = readingIndex(z);
  if (options_.elementary == ElementaryModel::kDirac) return r == k ? 0.0 : kNegInf;
  const double c = k - 0.5;
  const double is = inv_sigma_[static_cast<size_t>(k - 1)];
  const bool short_reflection = options_.elementary == ElementaryModel::kShortReflection;
  double mass = 0.0;
  if (r == n + 1) {
    mass = StdNormalMass((n - c) * is, INFINITY);
    if (short_reflection) mass += StdNormalMass(-INFINITY, (0.0 - c) * is);
  } else if (r == 1) {
    mass = StdNormalMass(short_reflection ? (0.0 - c) * is : -INFINITY, (1.0 - c) * is);
  } else {
    mass = StdNormalMass((r - 1 - c) * is, (r - c) * is);
  }
  // A difference of erfc can come out a hair negative when both ends underflow together.
  return LogOrNegInf(mass);
}

void TelemetricModel::evaluateLogs(Reading z, std::vector<double>* log_occ, std::vector<double>* log_emp,
                                   std::vector<double>* log_odds) const {
  const int n = options_.cells;
  const int r = readingIndex(z);
  // The k that can produce z, increasing: the low "no impact" range first, if any.
  std::vector<int> ks;
  auto add_range = [&](int first, int last) {
    for (int k = first; k <= last; ++k) ks.push_back(k);
  };
  if (r == n + 1) add_range(ni_low_first_, ni_low_last_);
  add_range(k_first_[static_cast<size_t>(r)], k_last_[static_cast<size_t>(r)]);
  const int w = static_cast<int>(ks.size());

  // Terms of the sums over k, as logs: lp = ln P_k(z), t = ln u^{k-1}(1-u) P_k(z).
  // pre[i] = ln Σ_{j<=i} e^{t_j}, suf[i] = ln Σ_{j>=i} e^{t_j}: every cell's left sum
  // (eq. 4 and 6) and right sum (eq. 6) are then one lookup.
  std::vector<double> scratch(static_cast<size_t>(3 * w));
  double* lp = scratch.data();
  double* pre = lp + w;
  double* suf = pre + w;
  for (int i = 0; i < w; ++i) {
    const int k = ks[static_cast<size_t>(i)];
    lp[i] = logElementary(k, z);
    const double t = (k - 1) * log_u_ + log_1mu_ + lp[i];
    pre[i] = i == 0 ? t : LogAdd(pre[i - 1], t);
  }
  for (int i = w - 1; i >= 0; --i) {
    const double t = (ks[static_cast<size_t>(i)] - 1) * log_u_ + log_1mu_ + lp[i];
    suf[i] = i == w - 1 ? t : LogAdd(suf[i + 1], t);
  }
  // eq. 6's u^{N-1} δ(Z = no impact): all N cells empty.
  const double all_empty = z.noImpact() ? (n - 1) * log_u_ : kNegInf;

  if (log_occ) log_occ->resize(static_cast<size_t>(n));
  if (log_emp) log_emp->resize(static_cast<size_t>(n));
  if (log_odds) log_odds->resize(static_cast<size_t>(n));
  // Cells x in [first, last] share left = Σ_{k<x}, right = Σ_{k>x} u^{k-1}(1-u)P_k(z)
  // and own = u^{x-1} P_x(z) (all logs).
  auto write = [&](int first, int last, double left, double right, double own) {
    if (first > last) return;
    const double occ = LogAdd(left, own);                                // eq. 4
    const double emp = LogAdd(LogAdd(left, right - log_u_), all_empty);  // eq. 6: u^{k-2} = u^{k-1}/u
    // Error model: P' = p_on P + (1 - p_on)/(N + 1).
    const double occ_p = LogAdd(log_pon_ + occ, log_err_);
    const double emp_p = LogAdd(log_pon_ + emp, log_err_);
    // 0/0: the reading is impossible under both hypotheses, so no evidence either way.
    const double lo = (occ_p == kNegInf && emp_p == kNegInf) ? 0.0 : occ_p - emp_p;
    const auto b = static_cast<std::ptrdiff_t>(first - 1), e = static_cast<std::ptrdiff_t>(last);
    if (log_occ) std::fill(log_occ->begin() + b, log_occ->begin() + e, occ_p);
    if (log_emp) std::fill(log_emp->begin() + b, log_emp->begin() + e, emp_p);
    if (log_odds) std::fill(log_odds->begin() + b, log_odds->begin() + e, lo);
  };
  // Between the k that reach z, P_x(z) = 0 and both sums are constant: one value per gap.
  int x = 1;  // first cell not written yet
  for (int i = 0; i < w; ++i) {
    const int k = ks[static_cast<size_t>(i)];
    const double left = i > 0 ? pre[i - 1] : kNegInf;
    write(x, k - 1, left, suf[i], kNegInf);
    write(k, k, left, i + 1 < w ? suf[i + 1] : kNegInf, (k - 1) * log_u_ + lp[i]);
    x = k + 1;
  }
  write(x, n, w > 0 ? pre[w - 1] : kNegInf, kNegInf, kNegInf);
}

void TelemetricModel::evaluate(Reading z, std::vector<double>& log_odds) const {
  evaluateLogs(z, nullptr, nullptr, &log_odds);
}

void TelemetricModel::evaluateProbabilities(Reading z, std::vector<double>& p_occ, std::vector<double>& p_emp) const {
  evaluateLogs(z, &p_occ, &p_emp, nullptr);
  for (double& p : p_occ) p = std::exp(p);
  for (double& p : p_emp) p = std::exp(p);
}

}  // namespace tessera
