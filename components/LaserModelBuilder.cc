#include "components/LaserModelBuilder.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tessera {

Expected<LaserModelBuilder> LaserModelBuilder::Create(const LaserModelOptions& options) {
  LaserModelBuilder b(options);
  if (options.elementary == "dirac") return b;
  TelemetricModelOptions to;
  auto kind = ParseElementaryModel(options.elementary);
  if (!kind) return kind.error();
  to.elementary = *kind;
  to.sigma_m = options.sigma_m;
  to.prior_empty = options.model.prior_empty;
  to.p_on = options.model.p_on;
  to.cell_m = options.model.range_cell_m;
  // Long enough for any sensor here (the SICK's 81.91 m; logs' codes are below).
  to.cells = static_cast<int>(std::ceil(81.91 / options.model.range_cell_m));
  auto m = TelemetricScanModel::Create(to, options.model.no_return);
  if (!m) return m.error();
  b.general_.emplace(std::move(*m));
  b.general_max_m_ = to.cells * to.cell_m;
  return b;
}

double LaserModelBuilder::maxRepresentableM() const {
  if (general_) return general_max_m_;
  // The Dirac model's limits: at most 65535 radial cells (half a cell kept below, so
  // that the ceil of the cell count cannot round over), and max_range_m < 10 km.
  return std::min(65534.5 * options_.model.range_cell_m, 9999.0);
}

Expected<PolarModel> LaserModelBuilder::build(const LaserScan& scan, ModelBuildStats* stats,
                                              int* beams_beyond_model) {
  auto build_one = [&](const LaserScan& s) {
    return general_ ? general_->build(s, stats) : BuildDiracModel(s, options_.model, stats);
  };
  const double limit_m = maxRepresentableM();
  if (beams_beyond_model != nullptr) *beams_beyond_model = 0;
  if (!(std::isfinite(scan.max_range_m) && scan.max_range_m > limit_m)) return build_one(scan);
  LaserScan clamped = scan;
  clamped.max_range_m = limit_m;
  int beyond = 0;
  for (float& r : clamped.ranges_m) {
    if (!(static_cast<double>(r) >= limit_m)) continue;  // NaN and nearer readings unchanged
    if (static_cast<double>(r) < scan.max_range_m) ++beyond;  // a return, not a no-return code
    r = std::numeric_limits<float>::infinity();
  }
  if (beams_beyond_model != nullptr) *beams_beyond_model = beyond;
  return build_one(clamped);
}

}  // namespace tessera
