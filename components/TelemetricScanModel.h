#pragma once
// A whole scan through the general telemetric model (TelemetricModel, eq. 4 and 6
// over any elementary model). A beam's log-odds depend only on its reading cell
// (the geometry is fixed per sensor), so each reading's beam is evaluated once
// and reused: after warm-up a 361-beam scan is 361 copies. The cache holds at most
// N + 1 beams of N floats (N = cells): 10.7 MB for the LMS-291 at 5 cm (N = 1639);
// it fills lazily, so a scan only pays for the readings it contains.
#include <memory>
#include <vector>

#include "components/DiracModel.h"
#include "components/LaserScan.h"
#include "components/TelemetricModel.h"
#include "core/PolarModel.h"

namespace tessera {

class TelemetricScanModel {
 public:
  // options.cells is the beam length; scans must have max_range_m <= cells * cell_m.
  static Expected<TelemetricScanModel> Create(TelemetricModelOptions options, NoReturnPolicy no_return);

  // Invalid readings (NaN, negative, below min range) are dropped and counted;
  // a range count that contradicts the geometry is an error.
  Expected<PolarModel> build(const LaserScan& scan, ModelBuildStats* stats = nullptr);
  size_t cachedBeams() const { return cached_; }

 private:
  TelemetricScanModel(TelemetricModel model, NoReturnPolicy no_return);
  const std::vector<float>& beamFor(Reading z);

  std::unique_ptr<TelemetricModel> model_;
  NoReturnPolicy no_return_;
  std::vector<std::vector<float>> by_reading_;  // index = reading cell, 0 = no impact
  std::vector<double> scratch_;
  size_t cached_ = 0;
};

}  // namespace tessera
