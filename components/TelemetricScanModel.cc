#include "components/TelemetricScanModel.h"

#include <cmath>

namespace tessera {

Expected<TelemetricScanModel> TelemetricScanModel::Create(TelemetricModelOptions options, NoReturnPolicy no_return) {
  auto m = TelemetricModel::Create(std::move(options));
  if (!m) return m.error();
  return TelemetricScanModel(std::move(*m), no_return);
}

TelemetricScanModel::TelemetricScanModel(TelemetricModel model, NoReturnPolicy no_return)
    : model_(std::make_unique<TelemetricModel>(std::move(model))), no_return_(no_return) {
  by_reading_.resize(static_cast<size_t>(model_->cells()) + 1);
}

const std::vector<float>& TelemetricScanModel::beamFor(Reading z) {
  std::vector<float>& beam = by_reading_[static_cast<size_t>(z.cell)];
  if (beam.empty()) {
    model_->evaluate(z, scratch_);
    beam.assign(scratch_.begin(), scratch_.end());
    ++cached_;
  }
  return beam;
}

Expected<PolarModel> TelemetricScanModel::build(const LaserScan& scan, ModelBuildStats* stats) {
  if (auto s = scan.geometry.validate(); !s) return s.error();
  if (static_cast<int>(scan.ranges_m.size()) != scan.geometry.beam_count)
    return MakeError(ErrorKind::kInconsistent, "scan has " + std::to_string(scan.ranges_m.size()) +
                                                   " ranges but its geometry declares " +
                                                   std::to_string(scan.geometry.beam_count) + " beams");
  const TelemetricModelOptions& o = model_->options();
  if (!(scan.max_range_m <= o.cells * o.cell_m + 1e-9))
    return MakeError(ErrorKind::kOutOfRange, "scan max_range_m " + std::to_string(scan.max_range_m) +
                                                 " exceeds the model's " + std::to_string(o.cells * o.cell_m) + " m");
  const RadialGeometry radial{0.0, o.cell_m, o.cells};
  if (auto s = ValidateModelSize(scan.geometry, radial); !s) return s.error();
  PolarModel model(scan.geometry, radial);
  ModelBuildStats local;
  for (int b = 0; b < scan.geometry.beam_count; ++b) {
    const double r = scan.ranges_m[static_cast<size_t>(b)];
    if (std::isnan(r) || r < 0.0 || r < scan.min_range_m) {
      ++local.beams_invalid;
      continue;
    }
    Reading z = Reading::NoImpact();
    if (r >= scan.max_range_m) {
      ++local.beams_no_return;
      if (no_return_ == NoReturnPolicy::kDiscard) continue;
    } else {
      auto reading = model_->readingFromRange(r);
      if (!reading) {
        ++local.beams_invalid;
        continue;
      }
      z = *reading;
      if (z.noImpact()) {  // beyond the model's last cell
        ++local.beams_no_return;
        if (no_return_ == NoReturnPolicy::kDiscard) continue;
      } else {
        ++local.beams_hit;
      }
    }
    const std::vector<float>& v = beamFor(z);
    std::copy(v.begin(), v.end(), model.beam(b));
  }
  if (stats != nullptr) *stats = local;
  return model;
}

}  // namespace tessera
