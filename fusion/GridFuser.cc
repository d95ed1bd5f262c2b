#include "fusion/GridFuser.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "core/Check.h"

namespace tessera {

Status GridFuserOptions::validate() const {
  if (!(cell_m >= 1e-3 && cell_m <= 10.0)) return MakeError(ErrorKind::kInvalidArgument, "cell_m must be in [0.001, 10] m");
  if (!(clamp_log_odds > 0.0f && std::isfinite(clamp_log_odds)))
    return MakeError(ErrorKind::kInvalidArgument, "clamp_log_odds must be finite and > 0");
  if (!(max_footprint_cells >= 1.0)) return MakeError(ErrorKind::kInvalidArgument, "max_footprint_cells must be >= 1");
  if (!(safety_radius_m >= 0.0 && safety_radius_m <= 100.0))
    return MakeError(ErrorKind::kInvalidArgument, "safety_radius_m must be in [0, 100] m");
  return OkStatus();
}

GridFuser::GridFuser(GridFuserOptions options, std::unique_ptr<WarpBackend> backend)
    : options_(options), backend_(std::move(backend)), grid_(options.cell_m) {
  TESSERA_CHECK(options_.validate().ok());
  TESSERA_CHECK(backend_ != nullptr);
}

bool WorstCaseInCell(const PolarModel& model, const Pose2& T_world_sensor, double cell_m, int64_t ix, int64_t iy,
                     int lattice, float* worst) {
  const BeamGeometry& bg = model.beams();
  const RadialGeometry& rg = model.radial();
  const Pose2 T_sensor_world = T_world_sensor.inverse();
  bool any = false;
  float best = -INFINITY;
  for (int sy = 0; sy < lattice; ++sy) {
    for (int sx = 0; sx < lattice; ++sx) {
      const Eigen::Vector2d p_world((static_cast<double>(ix) + (sx + 0.5) / lattice) * cell_m,
                                    (static_cast<double>(iy) + (sy + 0.5) / lattice) * cell_m);
      const Eigen::Vector2d p = T_sensor_world * p_world;
      const double rho = p.norm();
      const double a = std::atan2(p.y(), p.x());
      // Angle from the first beam, in [-half a step, 2 pi - half a step): a fan of any width.
      double d = a - bg.first_angle_rad;
      while (d < -0.5 * std::abs(bg.angle_increment_rad)) d += 2.0 * M_PI;
      while (d >= 2.0 * M_PI - 0.5 * std::abs(bg.angle_increment_rad)) d -= 2.0 * M_PI;
      const int b = bg.angle_increment_rad == 0.0 ? 0 : static_cast<int>(std::lround(d / bg.angle_increment_rad));
      if (b < 0 || b >= bg.beam_count) continue;
      if (std::abs(Pose2::NormalizeAngle(a - bg.angleOf(b))) > 0.5 * bg.beam_aperture_rad) continue;
      // Cell i covers ]first + i*dr, first + (i+1)*dr] (core/PolarModel.h).
      const int i = static_cast<int>(std::ceil((rho - rg.first_range_m) / rg.cell_m)) - 1;
      if (i < 0 || i >= rg.cell_count) continue;
      any = true;
      best = std::max(best, model.at(b, i));
    }
  }
  if (any) *worst = best;
  return any;
}

void GridFuser::applySafetyRadius(const SensorModelSample& sample, const Pose2& T_world_sensor) {
  const double r = options_.safety_radius_m, cell = options_.cell_m;
  const CellBounds& fp = scratch_.region;
  const int64_t x0 = std::max(fp.min_x, static_cast<int64_t>(std::floor((T_world_sensor.x_m - r) / cell)));
  const int64_t x1 = std::min(fp.max_x, static_cast<int64_t>(std::floor((T_world_sensor.x_m + r) / cell)) + 1);
  const int64_t y0 = std::max(fp.min_y, static_cast<int64_t>(std::floor((T_world_sensor.y_m - r) / cell)));
  const int64_t y1 = std::min(fp.max_y, static_cast<int64_t>(std::floor((T_world_sensor.y_m + r) / cell)) + 1);
  // 4 x 4 points per cell: a polar cell narrower than a quarter of a grid cell can
  // be missed, which at 0.5 degree beams happens only within ~1.4 m at 5 cm cells.
  constexpr int kLattice = 4;
  for (int64_t iy = y0; iy < y1; ++iy) {
    for (int64_t ix = x0; ix < x1; ++ix) {
      const double dx = (static_cast<double>(ix) + 0.5) * cell - T_world_sensor.x_m;
      const double dy = (static_cast<double>(iy) + 0.5) * cell - T_world_sensor.y_m;
      if (dx * dx + dy * dy > r * r) continue;
      float worst = 0.0f;
      if (WorstCaseInCell(sample.model, T_world_sensor, cell, ix, iy, kLattice, &worst))
        scratch_.values[static_cast<size_t>((iy - fp.min_y) * scratch_.width() + (ix - fp.min_x))] = worst;
    }
  }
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
    if (options_.safety_radius_m > 0.0) applySafetyRadius(sample, T_world_sensor);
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
  sc.last_T_world_vehicle = sample.T_world_vehicle;
  return OkStatus();
}

std::vector<ChunkKey> GridFuser::evictChunksFarFrom(double x_m, double y_m, double radius_m, size_t min_evictable) {
  const std::vector<ChunkKey> dirty = grid_.takeDirty();
  const std::unordered_set<ChunkKey, ChunkKeyHash> dirty_set(dirty.begin(), dirty.end());
  const double chunk_m = WorldGrid::kChunkCells * options_.cell_m;
  std::vector<ChunkKey> evict;
  grid_.forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk&) {
    const double dx = (k.cx + 0.5) * chunk_m - x_m, dy = (k.cy + 0.5) * chunk_m - y_m;
    if (dx * dx + dy * dy > radius_m * radius_m && !dirty_set.count(k)) evict.push_back(k);
  });
  if (evict.empty() || evict.size() < min_evictable) {
    for (const ChunkKey& k : dirty) grid_.markDirty(k);
    return {};
  }
  // WorldGrid cannot erase a chunk: rebuild it from the kept chunks (amortised by
  // min_evictable), then restore the dirty marks the copy overwrote.
  const std::unordered_set<ChunkKey, ChunkKeyHash> evict_set(evict.begin(), evict.end());
  WorldGrid kept(options_.cell_m);
  grid_.forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk& c) {
    if (!evict_set.count(k)) kept.setChunk(k, c.data());
  });
  (void)kept.takeDirty();
  for (const ChunkKey& k : dirty) kept.markDirty(k);
  grid_ = std::move(kept);
  counters_.chunks_evicted += evict.size();
  std::sort(evict.begin(), evict.end());
  return evict;
}

}  // namespace tessera
