#pragma once
// The opencv-remap comparator of `bench warp`: the polar model as a CV_32F image (rows
// = radial cells up to the scan's informative range, cols = beams), cv::remap with
// INTER_LINEAR and BORDER_CONSTANT 0 through CV_32FC1 maps computed once per sensor
// geometry and pose relative to the grid, plus a clamped add into a persistent dense
// float grid of the grid's size. Building the image is timed; building the maps is
// not (summary() reports it).
#include <opencv2/core.hpp>
#include <vector>

#include "bench/WarpComparator.h"

namespace tessera {

class RemapComparator final : public WarpComparator {
 public:
  explicit RemapComparator(float clamp_log_odds) : clamp_log_odds_(clamp_log_odds) {}
  std::string name() const override { return "opencv-remap"; }
  void prepare(const LaserScan& scan, const PolarModel& model, const Pose2& T_world_sensor, const CellBounds& grid,
               double cell_m) override;
  void warpAndFuse(const PolarModel& model) override;
  const GridPatch& update() override { return patch_; }
  std::string summary(int scans) const override;

 private:
  // Returns the milliseconds spent building maps (0 when they were cached).
  double prepareMaps(const PolarModel& model, const Pose2& T_world_sensor);

  float clamp_log_odds_;
  std::vector<double> key_;
  cv::Mat map_x_, map_y_, image_;
  GridPatch patch_;
  std::vector<float> fused_;
  std::vector<double> map_ms_;
};

}  // namespace tessera
