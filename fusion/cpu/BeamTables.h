#pragma once
// The per-beam tables of a warp, in the field-of-view frame (x axis on the middle of the
// field of view, beams renumbered counter-clockwise as j = 0..count-1): edge and slot
// directions (kept while the beam geometry stays the same, as for one sensor), and per
// scan each beam's extent and reach.
#include <vector>

#include "core/PolarModel.h"
#include "fusion/cpu/Vec.h"

namespace tessera::cpu {

class WorkerPool;

struct BeamTables {
  int count = 0;
  bool ccw = true;
  double inc = 0.0;         // angular slot of one beam (rad, > 0)
  double half_width = 0.0;  // half of a beam's angular footprint (rad)
  double first_centre = 0.0;
  std::vector<Vec> lo_edge, hi_edge;  // per beam: its clockwise and counter-clockwise edge rays
  std::vector<Vec> slot;              // count + 1 slot boundaries; slot s is [slot[s], slot[s+1])
  std::vector<double> reciprocal;     // reciprocal[n] = 1 / n, n = 0..count (a division per near cell otherwise)
  std::vector<Vec> edge_sum;          // count + 1 running sums of lo_edge - hi_edge
  std::vector<int> cells;             // per beam: informative cells (the rest are 0)
  std::vector<double> reach;          // per beam: radius (m) beyond which a cell centre sees 0

  int model_beam(int j) const { return ccw ? j : count - 1 - j; }
  // Slots that tile the whole turn (a spinning lidar) have the first and the last beam
  // as neighbours across the seam at +-pi.
  bool wraps() const { return count > 1 && count * inc >= 2.0 * M_PI - 1e-9; }
  int wrapped(int j) const { return j < 0 ? j + count : (j >= count ? j - count : j); }

  // The frame and the directions of `g`; the directions are recomputed only when the
  // geometry differs from the last call's.
  void setGeometry(const BeamGeometry& g);
  // Each beam's extent. The model caches them, so this is free when another consumer
  // (the fuser's footprint, another backend) already asked; otherwise it is a scan of
  // every beam's trailing zeros, shared out over the pool.
  void readExtents(const PolarModel& model, WorkerPool& pool);
  // Each beam's reach (cell centres past it see 0) for grid cells of half side
  // half_cell_m; returns the largest (0: no beam informs a cell).
  double computeReach(const RadialGeometry& rg, double half_cell_m);

 private:
  // The beam geometry the directions were computed for.
  int geometry_count_ = -1;
  double geometry_increment_ = 0.0, geometry_aperture_ = 0.0;
};

}  // namespace tessera::cpu
