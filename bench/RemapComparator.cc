#include "bench/RemapComparator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "bench/BenchClock.h"
#include "bench/SampleStatistics.h"

namespace tessera {

void RemapComparator::prepare(const LaserScan&, const PolarModel& model, const Pose2& T_world_sensor,
                              const CellBounds& grid, double cell_m) {
  patch_.reset(grid, cell_m);
  if (fused_.empty()) fused_.assign(static_cast<size_t>(patch_.width() * patch_.height()), 0.0f);
  const double map_ms = prepareMaps(model, T_world_sensor);
  if (map_ms > 0.0) map_ms_.push_back(map_ms);
}

double RemapComparator::prepareMaps(const PolarModel& model, const Pose2& T_world_sensor) {
  const BeamGeometry& g = model.beams();
  const RadialGeometry& r = model.radial();
  const double ox = T_world_sensor.x_m - static_cast<double>(patch_.region.min_x) * patch_.cell_m;
  const double oy = T_world_sensor.y_m - static_cast<double>(patch_.region.min_y) * patch_.cell_m;
  const std::vector<double> key = {g.first_angle_rad, g.angle_increment_rad, static_cast<double>(g.beam_count),
                                   r.first_range_m, r.cell_m, static_cast<double>(r.cell_count), ox, oy,
                                   T_world_sensor.yaw_rad, patch_.cell_m, static_cast<double>(patch_.width()),
                                   static_cast<double>(patch_.height())};
  if (key == key_) return 0.0;
  const int64_t t0 = BenchMonotonicNs();
  key_ = key;
  const int w = static_cast<int>(patch_.width()), h = static_cast<int>(patch_.height());
  map_x_.create(h, w, CV_32FC1);
  map_y_.create(h, w, CV_32FC1);
  // Angles relative to the middle of the field of view, so atan2 does not wrap inside it.
  const double mid = 0.5 * (g.first_angle_rad + g.angleOf(g.beam_count - 1));
  const double yaw = T_world_sensor.yaw_rad + mid;
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  const double inc = g.beam_count > 1 ? g.angle_increment_rad : 1.0;
  for (int gy = 0; gy < h; ++gy) {
    float* mx = map_x_.ptr<float>(gy);
    float* my = map_y_.ptr<float>(gy);
    for (int gx = 0; gx < w; ++gx) {
      const double ex = (gx + 0.5) * patch_.cell_m - ox, ey = (gy + 0.5) * patch_.cell_m - oy;
      const double fx = cy * ex + sy * ey, fy = -sy * ex + cy * ey;  // in the FOV-centred frame
      const double theta = mid + std::atan2(fy, fx);
      // Column b's centre is pixel x = b; row i's centre is the radial cell's middle.
      mx[gx] = static_cast<float>((theta - g.first_angle_rad) / inc);
      my[gx] = static_cast<float>((std::hypot(fx, fy) - r.first_range_m) / r.cell_m - 0.5);
    }
  }
  return MsSince(t0);
}

void RemapComparator::warpAndFuse(const PolarModel& model) {
  const int beams = model.beams().beam_count;
  int rows = 1;
  for (int b = 0; b < beams; ++b) rows = std::max(rows, model.extent(b));
  image_.create(rows, beams, CV_32FC1);
  for (int i = 0; i < rows; ++i) {
    float* row = image_.ptr<float>(i);
    for (int b = 0; b < beams; ++b) row[b] = model.at(b, i);
  }
  cv::Mat dst(static_cast<int>(patch_.height()), static_cast<int>(patch_.width()), CV_32FC1, patch_.values.data());
  cv::remap(image_, dst, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  for (size_t k = 0; k < fused_.size(); ++k)
    fused_[k] = std::clamp(fused_[k] + patch_.values[k], -clamp_log_odds_, clamp_log_odds_);
}

std::string RemapComparator::summary(int) const {
  char line[160];
  std::snprintf(line, sizeof line, "opencv-remap map building (untimed above): median %.3f ms over %zu builds",
                Percentile(map_ms_, 0.5), map_ms_.size());
  return line;
}

}  // namespace tessera
