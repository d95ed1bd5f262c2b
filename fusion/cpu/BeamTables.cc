#include "fusion/cpu/BeamTables.h"

#include <algorithm>
#include <cmath>

#include "fusion/cpu/WorkerPool.h"

namespace tessera::cpu {

void BeamTables::setGeometry(const BeamGeometry& g) {
  count = g.beam_count;
  ccw = g.angle_increment_rad >= 0.0;
  inc = count > 1 ? std::abs(g.angle_increment_rad) : g.beam_aperture_rad;
  // Footprints wider than the spacing overlap; like SamplingWarp, the nearer beam wins.
  half_width = 0.5 * std::min(g.beam_aperture_rad, inc);
  first_centre = -0.5 * (count - 1) * inc;
  cells.resize(count);
  // Edge and slot directions depend only on the beam geometry: recomputed (three
  // sincos a beam) only when it changes, as for a new sensor.
  if (geometry_count_ == count && geometry_increment_ == g.angle_increment_rad &&
      geometry_aperture_ == g.beam_aperture_rad)
    return;
  geometry_count_ = count;
  geometry_increment_ = g.angle_increment_rad;
  geometry_aperture_ = g.beam_aperture_rad;
  lo_edge.resize(count);
  hi_edge.resize(count);
  slot.resize(count + 1);
  for (int j = 0; j < count; ++j) {
    const double c = first_centre + j * inc;
    lo_edge[j] = Dir(c - half_width);
    hi_edge[j] = Dir(c + half_width);
    slot[j] = Dir(c - 0.5 * inc);
  }
  slot[count] = Dir(first_centre + (count - 0.5) * inc);
  reciprocal.resize(count + 1);
  reciprocal[0] = 0.0;
  for (int n = 1; n <= count; ++n) reciprocal[n] = 1.0 / n;
  edge_sum.resize(count + 1);
  edge_sum[0] = {0.0, 0.0};
  for (int j = 0; j < count; ++j)
    edge_sum[j + 1] = {edge_sum[j].x + lo_edge[j].x - hi_edge[j].x, edge_sum[j].y + lo_edge[j].y - hi_edge[j].y};
}

void BeamTables::readExtents(const PolarModel& model, WorkerPool& pool) {
  if (model.extentsCached()) {
    for (int j = 0; j < count; ++j) cells[j] = model.extent(model_beam(j));
    return;
  }
  constexpr int kBeamsPerTask = 64;
  pool.run((count + kBeamsPerTask - 1) / kBeamsPerTask, [&](int64_t task) {
    const int end = std::min<int>(count, static_cast<int>(task + 1) * kBeamsPerTask);
    for (int j = static_cast<int>(task) * kBeamsPerTask; j < end; ++j) cells[j] = model.extent(model_beam(j));
  });
}

double BeamTables::computeReach(const RadialGeometry& rg, double half_cell_m) {
  const double r0 = rg.first_range_m, dr = rg.cell_m;
  reach.resize(count);
  double reach_max = 0.0;
  for (int j = 0; j < count; ++j) {
    reach[j] = cells[j] > 0 ? r0 + cells[j] * dr + half_cell_m : 0.0;  // cell centres past it see 0
    reach_max = std::max(reach_max, reach[j]);
  }
  return reach_max;
}

}  // namespace tessera::cpu
