#pragma once
// The seam between a polar sensor model and the Cartesian grid (MODELS.md §3).
// A backend writes, for every cell of a world-aligned patch, the log-odds update
// the model implies for that cell: g(r) = Σ_i area(i ∩ r)/area(r) · f(i) for the
// exact overlay, an approximation of it for every other backend. Cells the model
// says nothing about get 0.
#include <string_view>
#include <vector>

#include "core/Expected.h"
#include "core/PolarModel.h"
#include "core/Pose2.h"
#include "core/WorldGrid.h"

namespace tessera {

// A dense, world-aligned window of cells: cell (ix, iy) of the world grid is
// values[(iy - region.min_y) * width() + (ix - region.min_x)].
struct GridPatch {
  CellBounds region;
  double cell_m = 0.05;
  std::vector<float> values;

  int64_t width() const { return region.max_x - region.min_x; }
  int64_t height() const { return region.max_y - region.min_y; }
  void reset(const CellBounds& r, double cell) {
    region = r;
    cell_m = cell;
    values.assign(static_cast<size_t>(width() * height()), 0.0f);
  }
  float at(int64_t ix, int64_t iy) const {
    return values[static_cast<size_t>((iy - region.min_y) * width() + (ix - region.min_x))];
  }
};

// World cells that a model seen from T_world_sensor can touch: the bounding box of
// its field-of-view sector up to the model's informative range, one cell of margin.
CellBounds ModelFootprint(const PolarModel& model, const Pose2& T_world_sensor, double cell_m);

class WarpBackend {
 public:
  virtual ~WarpBackend() = default;
  virtual std::string_view name() const = 0;
  // Fills out.values for out.region (already sized by the caller).
  virtual Status warp(const PolarModel& model, const Pose2& T_world_sensor, GridPatch& out) = 0;
};

}  // namespace tessera
