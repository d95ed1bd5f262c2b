#pragma once
// The exact reference warp (paper 000, eq. 20 and Algorithm 1; docs/models.md §3): the
// map overlay of the polar and the Cartesian subdivisions,
//   g(r) = Σ_i area(i ∩ r) / area(r) · f(i).
//
// Polar cell (beam b, radial cell i) is the annular sector between radii
// first_range + i·dr and first_range + (i+1)·dr and the beam's two edge angles,
// approximated by a polygon: each arc is cut into chords, as few as keep the
// symmetric difference between the polygon and the true sector below
// max_relative_area_error of the sector's area (chord segments r²/2·(α - sin α),
// half the budget to each of the cell's two arcs). The number of chords is chosen
// per arc, not per cell, and neighbours compute shared vertices with the same
// expression, so the polygons of one scan tile its field of view with no gap and no
// overlap: weights of a Cartesian cell wholly inside the field of view sum to 1.
//
// Beam edges: with several beams whose aperture reaches the angle step, beam b spans
// [θ_b - step/2, θ_b + step/2] (wider apertures are cut at the bisector between
// beams, the nearest-beam rule every other backend uses); a narrower aperture, or a
// single beam, spans θ_b ± aperture/2.
//
// Clipping: each polygon is sliced by the grid lines, first into columns, then each
// column into cells (Sutherland–Hodgman against one axis-aligned line at a time,
// each cut shared by the two sides). Hand-written rather than Boost.Geometry because
// the window is always an axis-aligned line, which makes each cut one comparison and
// one interpolation, and slicing visits each vertex once per column instead of once
// per cell. The sector polygon is not convex (its inner chain bends towards the
// origin), but Sutherland–Hodgman against a half-plane keeps the winding number of
// every point in the kept half; the only artefacts are zero-width edges along the
// cut line, which add no area, so shoelace areas of the pieces are exact.
//
// Cost and cache: the weights depend only on the beam geometry, the radial geometry,
// T_world_sensor and the cell size, so they are kept per such key in an LRU of
// cache_entries entries and computed lazily, per polar cell, the first time a model
// with a non-zero value there is warped into a patch that polar cell's bounding box
// meets. A miss costs one polygon slice per polar cell used (more for long outdoor
// beams); a hit costs one multiply-add per stored weight (docs/warp.md has the times).
// Memory per entry: 8 bytes per polar cell up to the furthest one used, plus
// 16 bytes per (polar cell, Cartesian cell) overlap (megabytes for a 361-beam scan at
// 5 cm). A real sensor's pose changes every scan, so in production
// every scan is a miss: this backend is a reference, not a fast path.
#include <cstdint>
#include <list>
#include <memory>
#include <vector>

#include "fusion/WarpBackend.h"

namespace tessera {

struct ExactOverlayWarpOptions {
  double max_relative_area_error = 1e-6;  // |polygon Δ sector| / sector area, per polar cell
  int max_chords_per_arc = 8192;          // geometries needing more are refused (kOutOfRange)
  int cache_entries = 4;                  // LRU of weight tables, one per sensor geometry and pose
  Status validate() const;
};

// One polar cell's share of one Cartesian cell: area(i ∩ r) / area(r).
struct PolarOverlap {
  int beam = 0;
  int radial_cell = 0;
  double weight = 0.0;
};

// One Cartesian cell met by one polar cell, with the same weight as above.
struct GridOverlap {
  int64_t ix = 0;
  int64_t iy = 0;
  double weight = 0.0;
};

struct OverlayCacheStats {
  uint64_t hits = 0;
  uint64_t misses = 0;
  uint64_t polar_cells_computed = 0;
};

class ExactOverlayWarp final : public WarpBackend {
 public:
  explicit ExactOverlayWarp(ExactOverlayWarpOptions options = {});
  ~ExactOverlayWarp() override;
  ExactOverlayWarp(const ExactOverlayWarp&) = delete;
  ExactOverlayWarp& operator=(const ExactOverlayWarp&) = delete;

  std::string_view name() const override { return "exact"; }
  Status warp(const PolarModel& model, const Pose2& T_world_sensor, GridPatch& out) override;

  // The overlay weights themselves, through the same cache and code as warp(), for
  // tests and tools. Every polar cell meeting world cell (ix, iy), in beam then
  // radial order.
  Expected<std::vector<PolarOverlap>> overlapsOfGridCell(const BeamGeometry& beams, const RadialGeometry& radial,
                                                         const Pose2& T_world_sensor, double cell_m, int64_t ix,
                                                         int64_t iy);
  // Every Cartesian cell that polar cell (beam, radial_cell) meets, in row order.
  Expected<std::vector<GridOverlap>> overlapsOfPolarCell(const BeamGeometry& beams, const RadialGeometry& radial,
                                                         const Pose2& T_world_sensor, double cell_m, int beam,
                                                         int radial_cell);

  const OverlayCacheStats& cacheStats() const { return stats_; }

 private:
  struct Table;
  Expected<Table*> table(const BeamGeometry& beams, const RadialGeometry& radial, const Pose2& T_world_sensor,
                         double cell_m);

  ExactOverlayWarpOptions options_;
  std::list<std::unique_ptr<Table>> tables_;  // most recently used first
  OverlayCacheStats stats_;
  std::vector<double> accumulator_;
};

}  // namespace tessera
