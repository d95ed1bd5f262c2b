#include "fusion/cpu/BeamDirections.h"

#include <algorithm>
#include <cmath>

namespace tessera::cpu {

BeamDirections BeamDirections::Of(const BeamGeometry& g) {
  BeamDirections d;
  d.count = g.beam_count;
  d.angle_increment_rad = g.angle_increment_rad;
  d.beam_aperture_rad = g.beam_aperture_rad;
  const int count = g.beam_count;
  d.inc = count > 1 ? std::abs(g.angle_increment_rad) : g.beam_aperture_rad;
  // Footprints wider than the spacing overlap; like SamplingWarp, the nearer beam wins.
  d.half_width = 0.5 * std::min(g.beam_aperture_rad, d.inc);
  d.first_centre = -0.5 * (count - 1) * d.inc;
  d.lo_edge.resize(count);
  d.hi_edge.resize(count);
  d.slot.resize(count + 1);
  for (int j = 0; j < count; ++j) {
    const double c = d.first_centre + j * d.inc;
    d.lo_edge[j] = Dir(c - d.half_width);
    d.hi_edge[j] = Dir(c + d.half_width);
    d.slot[j] = Dir(c - 0.5 * d.inc);
  }
  d.slot[count] = Dir(d.first_centre + (count - 0.5) * d.inc);
  d.reciprocal.resize(count + 1);
  d.reciprocal[0] = 0.0;
  for (int n = 1; n <= count; ++n) d.reciprocal[n] = 1.0 / n;
  d.edge_sum.resize(count + 1);
  d.edge_sum[0] = {0.0, 0.0};
  for (int j = 0; j < count; ++j)
    d.edge_sum[j + 1] = {d.edge_sum[j].x + d.lo_edge[j].x - d.hi_edge[j].x,
                         d.edge_sum[j].y + d.lo_edge[j].y - d.hi_edge[j].y};
  return d;
}

std::shared_ptr<const BeamDirections> BeamDirectionCache::get(const BeamGeometry& g) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (size_t k = entries_.size(); k-- > 0;)
    if (entries_[k]->isFor(g)) {
      std::shared_ptr<const BeamDirections> hit = entries_[k];
      entries_.erase(entries_.begin() + static_cast<std::ptrdiff_t>(k));
      entries_.push_back(hit);
      return hit;
    }
  // Built under the lock: another lane asking for the same geometry waits for it
  // rather than building it twice; a new geometry is rare.
  auto built = std::make_shared<const BeamDirections>(BeamDirections::Of(g));
  ++built_;
  if (entries_.size() >= capacity_) entries_.erase(entries_.begin());
  entries_.push_back(built);
  return built;
}

size_t BeamDirectionCache::built() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return built_;
}

}  // namespace tessera::cpu
