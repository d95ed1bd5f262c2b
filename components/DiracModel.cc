#include "components/DiracModel.h"

#include <cmath>

#include "core/LogOdds.h"

namespace tessera {

Status DiracModelOptions::validate() const {
  if (!(prior_empty > 0.0 && prior_empty < 1.0))
    return MakeError(ErrorKind::kInvalidArgument, "prior_empty must be in ]0, 1[");
  if (!(p_on >= 0.0 && p_on <= 1.0)) return MakeError(ErrorKind::kInvalidArgument, "p_on must be in [0, 1]");
  if (!(range_cell_m >= 1e-3 && range_cell_m <= 10.0))
    return MakeError(ErrorKind::kInvalidArgument, "range_cell_m must be in [0.001, 10] m");
  return OkStatus();
}


DiracBeamValues DiracLogOdds(int z, int n, double u, double p_on) {
  const double log_u = std::log(u), log_1mu = std::log1p(-u);
  const double log_e = LogOrNegInf((1.0 - p_on) / (n + 1));  // error-model floor
  const double log_pon = LogOrNegInf(p_on);
  // At the hit: occ = p_on u^{z-1} + e, emp = e.
  const double occ_hit = LogAdd(log_pon + (z - 1) * log_u, log_e);
  // Before the hit (cell p < z): occ = e, emp = p_on u^{z-2} (1-u) + e.
  const double emp_before = LogAdd(log_pon + (z - 2) * log_u + log_1mu, log_e);
  return {log_e - emp_before, occ_hit - log_e};
}

double DiracNoImpactLogOdds(int n, double u, double p_on) {
  const double log_e = LogOrNegInf((1.0 - p_on) / (n + 1));
  // occ: the first occupied cell would have been seen, so only the error floor; emp: u^{n-1}.
  const double emp = LogAdd(LogOrNegInf(p_on) + (n - 1) * std::log(u), log_e);
  return log_e - emp;
}

Expected<PolarModel> BuildDiracModel(const LaserScan& scan, const DiracModelOptions& options,
                                     ModelBuildStats* stats) {
  if (auto s = options.validate(); !s) return s.error();
  if (auto s = scan.geometry.validate(); !s) return s.error();
  if (static_cast<int>(scan.ranges_m.size()) != scan.geometry.beam_count)
    return MakeError(ErrorKind::kInconsistent, "scan has " + std::to_string(scan.ranges_m.size()) +
                                                   " ranges but its geometry declares " +
                                                   std::to_string(scan.geometry.beam_count) + " beams");
  if (!(std::isfinite(scan.max_range_m) && scan.max_range_m > 0.0 && scan.max_range_m < 1e4))
    return MakeError(ErrorKind::kInvalidArgument, "max_range_m must be finite and in ]0, 10 km[");
  RadialGeometry radial;
  radial.first_range_m = 0.0;
  radial.cell_m = options.range_cell_m;
  radial.cell_count = static_cast<int>(std::ceil(scan.max_range_m / options.range_cell_m - 1e-9));
  if (auto s = ValidateModelSize(scan.geometry, radial); !s) return s.error();
  const int n = radial.cell_count;
  PolarModel model(scan.geometry, radial);
  ModelBuildStats local;
  const double no_impact = DiracNoImpactLogOdds(n, options.prior_empty, options.p_on);
  for (int b = 0; b < scan.geometry.beam_count; ++b) {
    const double r = scan.ranges_m[static_cast<size_t>(b)];
    float* v = model.beam(b);
    // +inf is "no return" (the REP 117 convention); NaN, -inf and negatives are invalid.
    if (std::isnan(r) || r < 0.0 || r < scan.min_range_m) {
      ++local.beams_invalid;
      model.setWrittenExtent(b, 0);  // nothing written: the beam carries no information
      continue;
    }
    if (r >= scan.max_range_m) {
      ++local.beams_no_return;
      int written = 0;
      if (options.no_return == NoReturnPolicy::kNoImpact)
        for (; written < n; ++written) v[written] = static_cast<float>(no_impact);
      model.setWrittenExtent(b, written);
      continue;
    }
    ++local.beams_hit;
    // Cell k (1-based) covers ]k-1, k] * cell; a reading of exactly 0 falls in cell 1.
    const int z = std::clamp(static_cast<int>(std::ceil(r / options.range_cell_m)), 1, n);
    const DiracBeamValues d = DiracLogOdds(z, n, options.prior_empty, options.p_on);
    for (int i = 0; i < z - 1; ++i) v[i] = static_cast<float>(d.log_odds_before_hit);
    v[z - 1] = static_cast<float>(d.log_odds_at_hit);
    model.setWrittenExtent(b, z);  // cells beyond the hit stay 0 (the model is fresh)
  }
  if (stats != nullptr) *stats = local;
  return model;
}

}  // namespace tessera
