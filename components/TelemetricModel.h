#pragma once
// The general 1D telemetric sensor model of docs/models.md §2 (paper 000 §II-B):
// p(z | O_x) from eq. 4 (occupied) and eq. 6 (empty) summed over an elementary
// model P_k(Z), then the error model P' = p_on P + (1 - p_on)/(N + 1) (eq. 9-11).
// DiracModel has the closed form for the Dirac case; this evaluates the sums as
// written, for any of the elementary models, so the two can be checked against
// each other and so uncertain sensors (Gaussian σ) can be modelled at all.
//
// Numerics: u^{k-1} underflows for N in the thousands, so every term is kept as
// a logarithm and the sums over k are prefix/suffix log-sum-exps. Only the k for
// which P_k(z) is representable (non-zero in double) take part; see
// TelemetricModel.cc for the ±40σ window.
#include <string_view>
#include <utility>
#include <vector>

#include "core/Expected.h"

namespace tessera {

enum class ElementaryModel {
  kDirac,            // P_k(z) = 1 iff z = k
  kGaussian,         // N(k - 0.5, σ) discretised; mass below 0 folded into cell 1
  kShortReflection,  // as kGaussian, but mass on ]-inf, 0] is "no impact"
};

const char* ToString(ElementaryModel model);  // "dirac", "gaussian", "short-reflection"
Expected<ElementaryModel> ParseElementaryModel(std::string_view name);

struct TelemetricModelOptions {
  ElementaryModel elementary = ElementaryModel::kDirac;
  double sigma_m = 0.027;  // SICK LMS-291 median σ (000 §II-D); ignored by kDirac
  // Optional (range_m, sigma_m) rows, strictly increasing in range; σ is linearly
  // interpolated and clamped at the ends. Empty: constant sigma_m.
  std::vector<std::pair<double, double>> sigma_table_m;
  double prior_empty = 0.999;  // u: prior probability that a radial cell is EMPTY
  double p_on = 0.95;          // probability that a reading is correct (error model)
  double cell_m = 0.05;        // radial cell size
  int cells = 1639;            // N: cells of the beam (1639 * 5 cm ≈ the LMS-291's 81.91 m)
  Status validate() const;
};

// A reading: a radial cell 1..N, or "no impact" (nothing seen up to cell N).
struct Reading {
  static constexpr int kNoImpact = 0;
  int cell = kNoImpact;
  bool noImpact() const { return cell == kNoImpact; }
  static Reading NoImpact() { return Reading{kNoImpact}; }
  static Reading AtCell(int c) { return Reading{c}; }
};

class TelemetricModel {
 public:
  // Validates the options and precomputes everything that depends only on the
  // geometry and σ (per-k centres and widths, the k-window of every reading).
  static Expected<TelemetricModel> Create(TelemetricModelOptions options);

  const TelemetricModelOptions& options() const { return options_; }
  int cells() const { return options_.cells; }

  // Range in metres to a reading: cell = ceil(r / cell_m) (r = 0 gives cell 1),
  // beyond N cells (or +inf) is "no impact". A range within 1e-9 cell above a
  // boundary counts as that boundary, so k * cell_m maps back to cell k despite
  // rounding. NaN and negative ranges are kInvalidArgument.
  Expected<Reading> readingFromRange(double range_m) const;

  // log_odds[x-1] = ln P'(z | O_x = occ) / P'(z | O_x = emp) for x = 1..N (resized
  // to N). ±inf where exactly one of the two probabilities is 0 (only possible with
  // p_on = 1); 0 where both are (the reading is impossible under both hypotheses,
  // so it says nothing about the cell: no update). Precondition (checked, aborts):
  // the reading is no impact or a cell in 1..N.
  void evaluate(Reading z, std::vector<double>& log_odds) const;

  // p_occ[x-1] = P'(z | O_x = occ), p_emp[x-1] = P'(z | O_x = emp): the error-model
  // probabilities (the bare eq. 4/6 ones when p_on = 1). These may underflow to 0
  // for large N where the log-odds above stay finite.
  void evaluateProbabilities(Reading z, std::vector<double>& p_occ, std::vector<double>& p_emp) const;

  // ln P_k(z) of the elementary model, k = 1..N (for tests and plots).
  double logElementary(int k, Reading z) const;

 private:
  explicit TelemetricModel(TelemetricModelOptions options) : options_(std::move(options)) {}
  int readingIndex(Reading z) const;  // 1..N, N + 1 for no impact
  // ln P'(z|occ) and ln P'(z|emp) for every cell; either output may be null.
  void evaluateLogs(Reading z, std::vector<double>* log_occ, std::vector<double>* log_emp,
                    std::vector<double>* log_odds) const;

  TelemetricModelOptions options_;
  double log_u_ = 0, log_1mu_ = 0, log_pon_ = 0, log_err_ = 0;
  std::vector<double> inv_sigma_;        // per k (index k-1): 1 / σ_k, σ in cells
  // The k for which P_k(z) may be non-zero: per reading index 1..N+1 one range
  // [k_first_, k_last_] (empty when first > last), plus for "no impact" under short
  // reflection a second, low range (the mass below 0), kept apart so the empty middle
  // of the beam costs nothing.
  std::vector<int> k_first_, k_last_;
  int ni_low_first_ = 1, ni_low_last_ = 0;
};

}  // namespace tessera
