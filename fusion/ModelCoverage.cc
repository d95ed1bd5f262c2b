#include "fusion/ModelCoverage.h"

#include <algorithm>
#include <cmath>

namespace tessera {

namespace {
constexpr double kPi = 3.14159265358979323846;
// Bins of the full turn: fewer, wider bins draw a looser region in fewer triangles. A
// software rasterizer pays per triangle about what it pays for a hundred fragments;
// 32 bins measured best of 16 to 128 on llvmpipe (docs/gpu.md).
constexpr int kBins = 32;
}  // namespace

int64_t AppendModelCoverage(const PolarModel& model, const Pose2& T_world_sensor, int64_t min_x, int64_t min_y,
                            double cell_m, std::vector<float>& xy) {
  const BeamGeometry& g = model.beams();
  const RadialGeometry& rg = model.radial();
  const int count = g.beam_count;
  if (count <= 0) return 0;
  const double inc = count > 1 ? g.angle_increment_rad : g.beam_aperture_rad;  // as the shaders' DrawParams
  const double inc_abs = std::abs(inc);
  const double hw = 0.5 * std::min(g.beam_aperture_rad, inc_abs);
  const double h = 0.5 * cell_m;
  // Each informative beam's angle (from the sensor's x axis) and reach, widened for the
  // shader's float rounding of rho (1e-7 relative) and of the cell's box.
  std::vector<double> angle, reach;
  double farthest = 0.0;
  for (int j = 0; j < count; ++j) {
    const int e = model.extent(j);
    if (e <= 0) continue;
    angle.push_back(g.angleOf(j));
    reach.push_back((rg.first_range_m + e * rg.cell_m + h) * (1.0 + 1e-5) + 1e-3 * cell_m);
    farthest = std::max(farthest, reach.back());
  }
  if (angle.empty()) return 0;

  const int bins = kBins;
  const double w = 2.0 * kPi / bins;
  const double cos_half = std::cos(0.5 * w);
  // Bin i spans sensor angles [-pi + i w, -pi + (i + 1) w); its boundary directions in
  // the world, computed once so that shared vertices are equal bit for bit.
  std::vector<double> dir_x(static_cast<size_t>(bins)), dir_y(static_cast<size_t>(bins));
  for (int i = 0; i < bins; ++i) {
    const double a = T_world_sensor.yaw_rad - kPi + i * w;
    dir_x[static_cast<size_t>(i)] = std::cos(a);
    dir_y[static_cast<size_t>(i)] = std::sin(a);
  }
  const double sx = T_world_sensor.x_m / cell_m - static_cast<double>(min_x);
  const double sy = T_world_sensor.y_m / cell_m - static_cast<double>(min_y);
  auto vertex = [&](int i, double radius_m) {
    const size_t b = static_cast<size_t>(((i % bins) + bins) % bins);
    xy.push_back(static_cast<float>(sx + radius_m / cell_m * dir_x[b]));
    xy.push_back(static_cast<float>(sy + radius_m / cell_m * dir_y[b]));
  };
  int64_t vertices = 0;
  const float centre[2] = {static_cast<float>(sx), static_cast<float>(sy)};

  // Band 0: a disc of radius d1 around the sensor, whole (near the sensor a cell's box
  // spans every direction).
  double inner = 4.0 * cell_m;
  for (int i = 0; i < bins; ++i) {
    xy.push_back(centre[0]), xy.push_back(centre[1]);
    vertex(i, inner), vertex(i + 1, inner);
    vertices += 3;
  }
  // Bands [inner, outer) doubling outwards, while a beam can reach past the inner chord.
  std::vector<double> reach_in(static_cast<size_t>(bins));
  std::vector<double> out(static_cast<size_t>(bins));
  for (; inner * cos_half < farthest; inner *= 2.0) {
    const double outer = 2.0 * inner;
    // Any point of the band's bins is at least inner * cos_half from the sensor: a
    // cell there sees beams up to h / that much farther round.
    const double margin = std::asin(std::min(1.0, h * (1.0 + 1e-3) / (inner * cos_half))) + 1e-6;
    std::fill(reach_in.begin(), reach_in.end(), 0.0);
    for (size_t j = 0; j < angle.size(); ++j) {
      const double lo = angle[j] - hw - margin + kPi, hi = angle[j] + hw + margin + kPi;
      const int b0 = static_cast<int>(std::floor(lo / w)), b1 = static_cast<int>(std::floor(hi / w));
      for (int b = b0; b <= b1 && b < b0 + bins; ++b) {
        double& r = reach_in[static_cast<size_t>(((b % bins) + bins) % bins)];
        r = std::max(r, reach[j]);
      }
    }
    // Drawn: a bin some point of which a beam reaches; to its outer chord, or to a chord
    // past its reach (a chord at r / cos_half holds the arc of radius r).
    for (int i = 0; i < bins; ++i) {
      const double r = reach_in[static_cast<size_t>(i)];
      out[static_cast<size_t>(i)] = r > inner * cos_half ? std::min(outer, r / cos_half) : 0.0;
    }
    for (int i = 0; i < bins; ++i) {
      const double o = out[static_cast<size_t>(i)];
      if (o == 0.0) continue;
      const double right = out[static_cast<size_t>((i + 1) % bins)];
      const double left = out[static_cast<size_t>((i + bins - 1) % bins)];
      // The polygon inner-left, inner-right, [neighbour's end on the right ray], outer-right,
      // outer-left, [neighbour's end on the left ray]; with a split ray as a fan from its centroid: every
      // side, the two pieces of a split ray included, is then an edge of a triangle, as
      // the neighbour's (a fan from a corner would leave a sliver on a split ray that a
      // cell centre next to the ray falls in twice).
      int ids[6];
      double radii[6];
      int n = 0;
      ids[n] = i, radii[n++] = inner;
      ids[n] = i + 1, radii[n++] = inner;
      if (right > inner && right < o) ids[n] = i + 1, radii[n++] = right;
      ids[n] = i + 1, radii[n++] = o;
      ids[n] = i, radii[n++] = o;
      if (left > inner && left < o) ids[n] = i, radii[n++] = left;
      if (n == 4) {  // no split ray: two triangles, their diagonal inside
        for (int k : {0, 1, 2, 0, 2, 3}) vertex(ids[k], radii[k]);
        vertices += 6;
        continue;
      }
      const size_t at = xy.size();
      for (int k = 0; k < n; ++k) vertex(ids[k], radii[k]);
      double cx = 0.0, cy = 0.0;
      for (int k = 0; k < n; ++k) cx += xy[at + 2 * k], cy += xy[at + 2 * k + 1];
      const float mid[2] = {static_cast<float>(cx / n), static_cast<float>(cy / n)};
      std::vector<float> corners(xy.begin() + static_cast<long>(at), xy.end());
      xy.resize(at);
      for (int k = 0; k < n; ++k) {
        const int l = (k + 1) % n;
        xy.push_back(mid[0]), xy.push_back(mid[1]);
        xy.push_back(corners[2 * k]), xy.push_back(corners[2 * k + 1]);
        xy.push_back(corners[2 * l]), xy.push_back(corners[2 * l + 1]);
        vertices += 3;
      }
    }
  }
  return vertices;
}

}  // namespace tessera
