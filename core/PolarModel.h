#pragma once
// The per-scan polar model that every sensor component produces and every warp
// backend consumes: for each beam, log p(z|occ)/p(z|emp) per radial cell.
// Radial cell i (0-based) covers radii ]first_range_m + i*cell_m, first_range_m + (i+1)*cell_m]
// (MODELS.md §2 numbers cells from 1: cell k covers ]k-1, k]). Beam b is centred at
// first_angle_rad + b*angle_increment_rad and covers beam_aperture_rad around it.
#include <cstdint>
#include <string>
#include <vector>

#include "core/Expected.h"
#include "core/Pose2.h"

namespace tessera {

struct BeamGeometry {
  double first_angle_rad = 0.0;
  double angle_increment_rad = 0.0;
  int beam_count = 0;
  double beam_aperture_rad = 0.0;  // angular width of one beam's footprint

  double angleOf(int beam) const { return first_angle_rad + beam * angle_increment_rad; }
  Status validate() const;
};

struct RadialGeometry {
  double first_range_m = 0.0;
  double cell_m = 0.05;
  int cell_count = 0;

  double maxRange() const { return first_range_m + cell_m * cell_count; }
  Status validate() const;
};

class PolarModel {
 public:
  PolarModel() = default;
  // All values 0 (no information).
  PolarModel(BeamGeometry beams, RadialGeometry radial);

  const BeamGeometry& beams() const { return beams_; }
  const RadialGeometry& radial() const { return radial_; }
  float at(int beam, int cell) const { return values_[index(beam, cell)]; }
  float& at(int beam, int cell) { return values_[index(beam, cell)]; }
  const float* beam(int b) const { return values_.data() + index(b, 0); }
  float* beam(int b) { return values_.data() + index(b, 0); }
  // Cells at and beyond this index are 0 for beam b (used to bound work and wire size).
  int extent(int b) const;
  // Largest radius (m) carrying a non-zero value over all beams; 0 if none.
  double informativeRange() const;

 private:
  size_t index(int beam, int cell) const {
    return static_cast<size_t>(beam) * static_cast<size_t>(radial_.cell_count) + static_cast<size_t>(cell);
  }
  BeamGeometry beams_;
  RadialGeometry radial_;
  std::vector<float> values_;
};

// One model as it travels from a sensor to fusion, in pure form (the DDS adapter
// converts to and from the IDL type).
struct SensorModelSample {
  std::string sensor_id;
  uint64_t sequence = 0;
  int64_t stamp_ns = 0;
  Pose2 T_vehicle_sensor;
  Pose2 T_world_vehicle;
  PolarModel model;

  Pose2 T_world_sensor() const { return T_world_vehicle * T_vehicle_sensor; }
};

}  // namespace tessera
