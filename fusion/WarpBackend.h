#pragma once
// The seam between a polar sensor model and the Cartesian grid (docs/models.md §3).
// A backend computes, for the cells of a world-aligned window, the log-odds update
// the model implies for each cell: g(r) = Σ_i area(i ∩ r)/area(r) · f(i) for the
// exact overlay, an approximation of it for every other backend. Cells the model
// says nothing about get 0.
//
// Two output forms:
//   - warp(): a dense GridPatch, every cell of the caller's region written (tests,
//     comparisons);
//   - warpSparse(): only the cells the model can touch, as runs along rows
//     (SparsePatch). This is what the fuser and the benchmark use, so that the cost
//     of a scan grows with the cells it informs, not with the grid: a large grid
//     costs what a small one does for the same scan (docs/warp.md).
#include <string>
#include <string_view>
#include <vector>

#include "core/Expected.h"
#include "core/PolarModel.h"
#include "core/Pose2.h"
#include "core/WorldGrid.h"
#include "fusion/ModelFootprint.h"
#include "fusion/ResidentGrid.h"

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

// A sparse, world-aligned update: runs of cells along rows (core/WorldGrid.h's
// CellRun: cells [x0, x1) of world row iy, values from values[offset]). Runs are
// sorted by row, then x, and do not overlap; every cell outside them is 0. A run may
// hold zeros (a backend writes the cells it may touch, not only those it does).
struct SparsePatch {
  double cell_m = 0.05;
  std::vector<CellRun> runs;
  std::vector<float> values;

  void clear(double cell) {
    cell_m = cell;
    runs.clear();
    values.clear();
  }
  // Appends a run of n > 0 cells after the last one and returns its values (uninitialised).
  float* appendRun(int64_t iy, int64_t x0, int64_t n);
  // The value of one cell, 0 outside every run (binary search: for tests).
  float at(int64_t ix, int64_t iy) const;
  // Bounds of the runs; empty when there are none.
  CellBounds bounds() const;
  // Writes the runs into out over out.region (already sized), every other cell 0.
  void toDense(GridPatch& out) const;
};

class WarpBackend {
 public:
  virtual ~WarpBackend() = default;
  virtual std::string_view name() const = 0;
  // What a log should say of the backend as it runs (the device, the kernels chosen).
  virtual std::string description() const { return std::string(name()); }
  // Fills out.values for out.region (already sized by the caller).
  virtual Status warp(const PolarModel& model, const Pose2& T_world_sensor, GridPatch& out) = 0;
  // Writes into out (cleared first, out.cell_m = cell_m) the update of the cells of
  // `clip` that the model may touch. The default warps the model's footprint
  // (ModelFootprint, clipped) with warp() and keeps each row from its first to its
  // last non-zero cell; a backend that can bound its work per row (cpu) overrides it
  // and never touches the rest of `clip`.
  virtual Status warpSparse(const PolarModel& model, const Pose2& T_world_sensor, const CellBounds& clip, double cell_m,
                            SparsePatch& out);
  // The grid this backend can keep where it computes (fusion/ResidentGrid.h), or null.
  virtual ResidentGrid* residentGrid() { return nullptr; }

 private:
  GridPatch dense_scratch_;  // the default warpSparse's dense window, kept for its memory
};

}  // namespace tessera
