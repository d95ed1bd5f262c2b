#pragma once
// The per-beam tables of a warp, in the field-of-view frame (x axis on the middle of the
// field of view, beams renumbered counter-clockwise as j = 0..count-1): edge and slot
// directions (BeamDirections, shared by every warp of the same beam geometry), and per
// scan each beam's extent and reach.
#include <memory>
#include <vector>

#include "core/PolarModel.h"
#include "fusion/cpu/BeamDirections.h"
#include "fusion/cpu/Vec.h"

namespace tessera::cpu {

class WorkerPool;

struct BeamTables {
  int count = 0;
  bool ccw = true;
  double inc = 0.0;         // angular slot of one beam (rad, > 0)
  double half_width = 0.0;  // half of a beam's angular footprint (rad)
  double first_centre = 0.0;
  std::shared_ptr<const BeamDirections> directions;  // of the current geometry
  std::vector<int> cells;             // per beam: informative cells (the rest are 0)
  std::vector<double> reach;          // per beam: radius (m) beyond which a cell centre sees 0

  int model_beam(int j) const { return ccw ? j : count - 1 - j; }
  // Slots that tile the whole turn (a spinning lidar) have the first and the last beam
  // as neighbours across the seam at +-pi.
  bool wraps() const { return count > 1 && count * inc >= 2.0 * M_PI - 1e-9; }
  int wrapped(int j) const { return j < 0 ? j + count : (j >= count ? j - count : j); }

  // Edge and slot directions (BeamDirections); reciprocal[n] = 1 / n (a division per
  // near cell otherwise).
  const std::vector<Vec>& lo_edge() const { return directions->lo_edge; }
  const std::vector<Vec>& hi_edge() const { return directions->hi_edge; }
  const std::vector<Vec>& slot() const { return directions->slot; }
  const std::vector<double>& reciprocal() const { return directions->reciprocal; }
  const std::vector<Vec>& edge_sum() const { return directions->edge_sum; }

  // The frame and the directions of `g`, from `cache` when the geometry differs from
  // the last call's.
  void setGeometry(const BeamGeometry& g, BeamDirectionCache& cache);
  // Each beam's extent. The model caches them, so this is free when another consumer
  // (the fuser's footprint, another backend) already asked; otherwise it is a scan of
  // every beam's trailing zeros, shared out over the pool.
  void readExtents(const PolarModel& model, WorkerPool& pool);
  // Each beam's reach (cell centres past it see 0) for grid cells of half side
  // half_cell_m; returns the largest (0: no beam informs a cell).
  double computeReach(const RadialGeometry& rg, double half_cell_m);
};

}  // namespace tessera::cpu
