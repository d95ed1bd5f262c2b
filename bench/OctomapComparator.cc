#include "bench/OctomapComparator.h"

#include <octomap/octomap.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "bench/SampleStatistics.h"

namespace tessera {

namespace {

struct OctomapScan {
  octomap::Pointcloud points;
  octomap::point3d origin;
  double prob_hit = 0.7, prob_miss = 0.4;
};

OctomapScan MakeOctomapScan(const LaserScan& scan, const PolarModel& model, const Pose2& T, double cell_m) {
  OctomapScan o;
  const float z = static_cast<float>(0.5 * cell_m);
  o.origin = octomap::point3d(static_cast<float>(T.x_m), static_cast<float>(T.y_m), z);
  std::vector<double> occ, emp;
  for (int b = 0; b < scan.geometry.beam_count; ++b) {
    const double r = scan.ranges_m[static_cast<size_t>(b)];
    if (!std::isfinite(r) || r < scan.min_range_m || r >= scan.max_range_m) continue;  // no return or invalid
    const Eigen::Vector2d p = T * Eigen::Vector2d(r * std::cos(scan.geometry.angleOf(b)), r * std::sin(scan.geometry.angleOf(b)));
    o.points.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), z);
    const int e = model.extent(b);
    if (e >= 1) occ.push_back(model.at(b, e - 1));
    if (e >= 2) emp.push_back(model.at(b, 0));
  }
  // OctoMap has one hit and one miss value per tree: the scan's median Dirac values.
  if (!occ.empty()) o.prob_hit = 1.0 / (1.0 + std::exp(-UpperMedian(occ)));
  if (!emp.empty()) o.prob_miss = 1.0 / (1.0 + std::exp(-UpperMedian(emp)));
  return o;
}

void ConfigureTree(octomap::OcTree& tree, const OctomapScan& s) {
  tree.setProbHit(s.prob_hit);
  tree.setProbMiss(s.prob_miss);
  // logodds(0) = -inf, logodds(1) = +inf: the widest the API allows, so nothing clamps.
  tree.setClampingThresMin(0.0);
  tree.setClampingThresMax(1.0);
}

// Log-odds of the voxel layer z in [0, cell) over the patch; 0 where unknown.
void ReadBack(const octomap::OcTree& tree, GridPatch& out) {
  std::fill(out.values.begin(), out.values.end(), 0.0f);
  const double c = out.cell_m, zc = 0.5 * c;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const double half = 0.5 * it.getSize();
    const octomap::point3d p = it.getCoordinate();
    if (zc < p.z() - half || zc >= p.z() + half) continue;
    const int64_t x0 = std::max<int64_t>(out.region.min_x, static_cast<int64_t>(std::floor((p.x() - half) / c + 0.5)));
    const int64_t x1 = std::min<int64_t>(out.region.max_x, static_cast<int64_t>(std::floor((p.x() + half) / c + 0.5)));
    const int64_t y0 = std::max<int64_t>(out.region.min_y, static_cast<int64_t>(std::floor((p.y() - half) / c + 0.5)));
    const int64_t y1 = std::min<int64_t>(out.region.max_y, static_cast<int64_t>(std::floor((p.y() + half) / c + 0.5)));
    for (int64_t iy = y0; iy < y1; ++iy)
      for (int64_t ix = x0; ix < x1; ++ix)
        out.values[static_cast<size_t>((iy - out.region.min_y) * out.width() + (ix - out.region.min_x))] =
            it->getLogOdds();
  }
}

class OctomapComparator final : public WarpComparator {
 public:
  explicit OctomapComparator(double cell_m) : persistent_(cell_m) {}
  std::string name() const override { return "octomap"; }

  void prepare(const LaserScan& scan, const PolarModel& model, const Pose2& T_world_sensor, const CellBounds& grid,
               double cell_m) override {
    scan_ = MakeOctomapScan(scan, model, T_world_sensor, cell_m);
    grid_ = grid;
    cell_m_ = cell_m;
  }

  void warpAndFuse(const PolarModel&) override {
    ConfigureTree(persistent_, scan_);
    persistent_.insertPointCloud(scan_.points, scan_.origin);
  }

  const GridPatch& update() override {
    octomap::OcTree fresh(cell_m_);
    ConfigureTree(fresh, scan_);
    fresh.insertPointCloud(scan_.points, scan_.origin);
    patch_.reset(grid_, cell_m_);
    ReadBack(fresh, patch_);
    return patch_;
  }

  std::string summary(int scans) const override {
    char line[160];
    std::snprintf(line, sizeof line, "octomap persistent tree after %d scans: %zu nodes, %.1f MB", scans,
                  persistent_.size(), static_cast<double>(persistent_.memoryUsage()) / 1e6);
    return line;
  }

 private:
  octomap::OcTree persistent_;
  OctomapScan scan_;
  CellBounds grid_{};
  double cell_m_ = 0.0;
  GridPatch patch_;
};

}  // namespace

std::unique_ptr<WarpComparator> MakeOctomapComparator(double cell_m) { return std::make_unique<OctomapComparator>(cell_m); }

}  // namespace tessera
