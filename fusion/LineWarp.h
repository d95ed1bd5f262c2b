#pragma once
// Line drawing, the usual robotics warp (docs/models.md §3; paper 000 §III-C-1): each
// beam is its centre ray, walked cell by cell over the Cartesian grid with the
// Amanatides–Woo DDA (the traversal OctoMap's computeRayKeys uses: every cell whose
// interior the ray crosses, one cell per grid-line crossing, so no gaps along the
// ray; a ray through a cell corner skips the zero-length diagonal neighbours).
//
// Rule per traversed cell: the ray's segment inside the cell is [t_in, t_out]
// (ranges from the sensor, clipped to the beam's informative range and the patch);
// the cell takes the model value of the radial cell holding the segment's midpoint
// range (t_in + t_out) / 2. Each beam contributes once to each cell it crosses (a
// straight ray enters a convex cell at most once), and beams are summed, as robotics
// stacks do when each ray is an independent measurement.
//
// That rule is what gives line drawing its two errors in Table I: near the origin a
// cell is crossed by many beams and receives the sum of all their values instead of
// the area-weighted mean (overcounting, up to beam_count·|l_emp| at the sensor's own
// cell); far from the origin the rays are further apart than a cell and the cells
// between them are never updated (Moiré holes). Beam apertures are ignored.
#include "fusion/WarpBackend.h"

namespace tessera {

class LineWarp final : public WarpBackend {
 public:
  std::string_view name() const override { return "line"; }
  Status warp(const PolarModel& model, const Pose2& T_world_sensor, GridPatch& out) override;
};

}  // namespace tessera
