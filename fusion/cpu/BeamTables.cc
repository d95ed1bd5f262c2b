#include "fusion/cpu/BeamTables.h"

#include <algorithm>
#include <cmath>

#include "fusion/cpu/WorkerPool.h"

namespace tessera::cpu {

void BeamTables::setGeometry(const BeamGeometry& g, BeamDirectionCache& cache) {
  if (directions == nullptr || !directions->isFor(g)) directions = cache.get(g);
  count = g.beam_count;
  ccw = g.angle_increment_rad >= 0.0;
  inc = directions->inc;
  half_width = directions->half_width;
  first_centre = directions->first_centre;
  cells.resize(count);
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
