#pragma once
// One laser scan to its inverse sensor model: the Dirac closed form (eq. 7-8,
// components/DiracModel.h) or the general model with a range noise (eq. 4, 6,
// components/TelemetricScanModel.h) for sensors whose noise matters at the cell size.
#include <optional>
#include <string>

#include "components/DiracModel.h"
#include "components/LaserScan.h"
#include "components/TelemetricScanModel.h"
#include "core/Expected.h"
#include "core/PolarModel.h"

namespace tessera {

struct LaserModelOptions {
  DiracModelOptions model;
  // dirac: the closed form; gaussian / short-reflection: the general model with sigma_m.
  std::string elementary = "dirac";
  double sigma_m = 0.027;
};

class LaserModelBuilder {
 public:
  // Errors: the options' (model.validate() is the caller's to check first, so that
  // its message comes before any DDS set-up).
  static Expected<LaserModelBuilder> Create(const LaserModelOptions& options);
  // A scan whose max_range_m is beyond what the model represents (maxRepresentableM())
  // is built with max_range_m lowered to that: its no-return readings stay no return,
  // and its returns beyond it become no return too (the beam was free at least that
  // far), counted in *beams_beyond_model. The scan is not dropped for them.
  Expected<PolarModel> build(const LaserScan& scan, ModelBuildStats* stats, int* beams_beyond_model = nullptr);
  // The longest max_range_m a model of these options can carry.
  double maxRepresentableM() const;

 private:
  explicit LaserModelBuilder(const LaserModelOptions& options) : options_(options) {}
  LaserModelOptions options_;
  std::optional<TelemetricScanModel> general_;  // empty: Dirac closed form
  double general_max_m_ = 0.0;                  // general_'s beam length (cells * cell_m)
};

}  // namespace tessera
