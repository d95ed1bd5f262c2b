#include "components/LaserModelBuilder.h"

#include <cmath>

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
  return b;
}

Expected<PolarModel> LaserModelBuilder::build(const LaserScan& scan, ModelBuildStats* stats) {
  return general_ ? general_->build(scan, stats) : BuildDiracModel(scan, options_.model, stats);
}

}  // namespace tessera
