#include "fusion/GridFuser.h"

#include <cmath>

#include "core/Check.h"

namespace tessera {

Status GridFuserOptions::validate() const {
  if (!(cell_m >= 1e-3 && cell_m <= 10.0)) return MakeError(ErrorKind::kInvalidArgument, "cell_m must be in [0.001, 10] m");
  if (!(clamp_log_odds > 0.0f && std::isfinite(clamp_log_odds)))
    return MakeError(ErrorKind::kInvalidArgument, "clamp_log_odds must be finite and > 0");
  if (!(max_footprint_cells >= 1.0)) return MakeError(ErrorKind::kInvalidArgument, "max_footprint_cells must be >= 1");
  return OkStatus();
}

GridFuser::GridFuser(GridFuserOptions options, std::unique_ptr<WarpBackend> backend)
    : options_(options), backend_(std::move(backend)), grid_(options.cell_m) {
  TESSERA_CHECK(options_.validate().ok());
  TESSERA_CHECK(backend_ != nullptr);
}

Status GridFuser::fuse(const SensorModelSample& sample) {
  SensorCounters& sc = sensors_[sample.sensor_id];
  auto reject = [&](Error e) -> Status {
    ++sc.rejected;
    ++counters_.rejected;
    e.message = "sensor '" + sample.sensor_id + "' seq " + std::to_string(sample.sequence) + ": " + e.message;
    return e;
  };
  if (sample.sensor_id.empty()) return reject(MakeError(ErrorKind::kInvalidArgument, "empty sensor id"));
  // Sequence 1 starts a new incarnation of the sensor process (it restarted).
  if (sc.fused > 0 && sample.sequence <= sc.last_sequence && sample.sequence != 1) {
    ++sc.out_of_order;
    return reject(MakeError(ErrorKind::kInconsistent, "sequence not above the last fused (" +
                                                          std::to_string(sc.last_sequence) + "): duplicate or out of order"));
  }
  if (!sample.T_world_vehicle.isFinite() || !sample.T_vehicle_sensor.isFinite())
    return reject(MakeError(ErrorKind::kInvalidArgument, "non-finite pose"));
  if (auto s = sample.model.beams().validate(); !s) return reject(s.error());
  if (auto s = sample.model.radial().validate(); !s) return reject(s.error());

  const Pose2 T_world_sensor = sample.T_world_sensor();
  const CellBounds fp = ModelFootprint(sample.model, T_world_sensor, options_.cell_m);
  if (!fp.empty()) {
    const double cells = static_cast<double>(fp.max_x - fp.min_x) * static_cast<double>(fp.max_y - fp.min_y);
    if (cells > options_.max_footprint_cells)
      return reject(MakeError(ErrorKind::kOutOfRange, "footprint of " + std::to_string(cells) +
                                                          " cells exceeds max_footprint_cells"));
    scratch_.reset(fp, options_.cell_m);
    if (auto s = backend_->warp(sample.model, T_world_sensor, scratch_); !s) return reject(s.error());
    // Check everything before touching the grid: one bad value must not half-apply a scan.
    for (float v : scratch_.values)
      if (std::isnan(v)) return reject(MakeError(ErrorKind::kInvalidArgument, "model produced NaN updates"));
    const int64_t w = scratch_.width();
    for (int64_t iy = fp.min_y; iy < fp.max_y; ++iy) {
      const float* row = scratch_.values.data() + (iy - fp.min_y) * w;
      for (int64_t ix = fp.min_x; ix < fp.max_x; ++ix) {
        const float v = row[ix - fp.min_x];
        if (v == 0.0f) continue;
        grid_.add(ix, iy, std::isinf(v) ? std::copysign(options_.clamp_log_odds, v) : v, options_.clamp_log_odds);
        ++counters_.cells_updated;
      }
    }
  }
  ++sc.fused;
  ++counters_.fused;
  sc.last_sequence = sample.sequence;
  sc.last_stamp_ns = sample.stamp_ns;
  return OkStatus();
}

}  // namespace tessera
