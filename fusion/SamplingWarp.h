#pragma once
// Adaptive sampling (paper 000, eq. 21): each Cartesian cell is sampled on an m×m
// lattice with m² ≈ dx² / (ρ·dρ·dθ), the ratio of Cartesian to polar cell area, and
// the samples are averaged (samples outside the field of view count as 0, so a
// cell half inside gets half the value, as in the exact area-weighted overlay).
#include "fusion/WarpBackend.h"

namespace tessera {

struct SamplingWarpOptions {
  int max_samples_per_axis = 16;  // caps the cost of cells right at the sensor
  Status validate() const;
};

class SamplingWarp final : public WarpBackend {
 public:
  explicit SamplingWarp(SamplingWarpOptions options = {});
  std::string_view name() const override { return "sampling"; }
  Status warp(const PolarModel& model, const Pose2& T_world_sensor, GridPatch& out) override;

 private:
  SamplingWarpOptions options_;
};

}  // namespace tessera
