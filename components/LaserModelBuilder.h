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
  Expected<PolarModel> build(const LaserScan& scan, ModelBuildStats* stats);

 private:
  explicit LaserModelBuilder(const LaserModelOptions& options) : options_(options) {}
  LaserModelOptions options_;
  std::optional<TelemetricScanModel> general_;  // empty: Dirac closed form
};

}  // namespace tessera
