#pragma once
// The direction tables of one beam geometry, in the field-of-view frame: each beam's
// edge rays, the slot boundaries, their running sums and 1/n. Three sincos a beam to
// build; they depend on the geometry alone, so they are built once per geometry and
// shared, read-only, by every warp of it: the sensors of a vehicle are often the same
// model, and fusion's lanes warp them in turn.
#include <cstddef>
#include <memory>
#include <mutex>
#include <vector>

#include "core/PolarModel.h"
#include "fusion/cpu/Vec.h"

namespace tessera::cpu {

struct BeamDirections {
  // The geometry they were built for.
  int count = 0;
  double angle_increment_rad = 0.0, beam_aperture_rad = 0.0;
  // The field-of-view frame (BeamTables).
  double inc = 0.0, half_width = 0.0, first_centre = 0.0;
  std::vector<Vec> lo_edge, hi_edge;  // per beam: its clockwise and counter-clockwise edge rays
  std::vector<Vec> slot;              // count + 1 slot boundaries; slot s is [slot[s], slot[s+1])
  std::vector<double> reciprocal;     // reciprocal[n] = 1 / n, n = 0..count
  std::vector<Vec> edge_sum;          // count + 1 running sums of lo_edge - hi_edge

  static BeamDirections Of(const BeamGeometry& g);
  bool isFor(const BeamGeometry& g) const {
    return count == g.beam_count && angle_increment_rad == g.angle_increment_rad &&
           beam_aperture_rad == g.beam_aperture_rad;
  }
};

// Tables by geometry, the most recently used kept (up to `capacity` geometries).
// Thread-safe: lanes on several threads share one.
class BeamDirectionCache {
 public:
  explicit BeamDirectionCache(size_t capacity = 16) : capacity_(capacity < 1 ? 1 : capacity) {}
  std::shared_ptr<const BeamDirections> get(const BeamGeometry& g);
  // Tables built so far (each geometry once while it stays in the cache).
  size_t built() const;

 private:
  mutable std::mutex mutex_;
  size_t capacity_;
  std::vector<std::shared_ptr<const BeamDirections>> entries_;  // most recently used last
  size_t built_ = 0;
};

}  // namespace tessera::cpu
