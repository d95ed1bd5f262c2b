#pragma once
// The fast CPU warp ("cpu"): an area-weighted polar-to-Cartesian resampling that
// costs O(cells the model informs), with no atan2 or table per cell, multi-threaded
// over rows.
//
// Per cell (centre p in the sensor frame, side dx) the exact overlay (docs/models.md §3,
// eq. 20) is approximated by treating the cell's footprint as a polar rectangle
// [rho - dx/2, rho + dx/2] x (dx wide across the beams):
//   g(p) = sum_b  w_b(p) * (1/dx) * integral_{rho-dx/2}^{rho+dx/2} f_b(r) dr
//   w_b(p) = max(0, min(dx/2, d_lo,b) + min(dx/2, d_hi,b)) / dx
// where d_lo,b / d_hi,b are the signed perpendicular distances from p to beam b's two
// edge rays (positive inside) and f_b is the beam's piecewise-constant model. The
// radial integral is exact (two cells read directly when dx <= radial cell, else
// per-beam prefix sums), the angular weight is the exact area fraction of a square cut
// by a line perpendicular to one of its axes. So magnification is a box filter rather
// than the bilinear tent of eq. 24-25: it reproduces area fractions, which matters for
// the Dirac hit cell (docs/warp.md gives the errors against ExactOverlayWarp).
//
// Where a cell spans many beams (rho < dx / sin(beam step), 2.9 m for 5 cm and 0.5°)
// the beams wholly inside its footprint are summed in O(1) through a summed-area table
// over (beam, radial cell) of the first few metres, the two partial ones individually:
// minification without mip levels and without their blur.
//
// Why not per-sensor gather tables: the table of a Cartesian offset depends on the
// vehicle's yaw and its sub-cell position. Keeping the angular error of a quantised
// yaw below a tenth of a 0.5° beam needs ~7,200 yaw bins, times sub-cell offsets, of
// tables of hundreds of thousands of cells each: gigabytes. Instead each row is
// walked incrementally: the beam containing a cell is tracked with cross products
// against precomputed beam-boundary directions (the angle along a line is monotonic),
// with one atan2 per row segment to (re)synchronise; near the sensor the interval of
// beams a cell spans follows from its angle, +-asin((dx/2) / rho). Only candidate cells are
// walked: per row, the intersection with a star polygon whose slot s reaches as far
// as any beam can weigh on a cell of it (the informative range of beams s-1..s+1, and
// of further beams up to where a cell no longer reaches them), scan-converted from its
// edges and bucketed by row block, plus the supersampled disc; the rest of a dense
// patch is only zero-filled, and warpSparse() writes the candidate cells alone, as
// row runs. So the cost grows with the cells a scan informs, not with the patch or
// the grid. Per-scan tables reuse their memory; each beam's extent comes from the
// model's cache (PolarModel::extent), and only the cells the window can reach are read.
//
// Cells within near_radius_cells of the sensor, where a cell is no longer close to a
// polar rectangle, are supersampled like SamplingWarp (eq. 21).
//
// Full-turn scanners (beam slots tiling 2*pi) wrap: the last beam neighbours the first.
//
// Results do not depend on the thread count (rows are independent; the row split only
// decides who computes a row).
//
// The stages of a warp live in fusion/cpu/: the worker pool (WorkerPool), the beam
// tables (BeamTables), the beam copy with its prefix sums and near summed-area table
// (BeamCopy), the candidate region (ZeroRadii, StarPolygon, CandidateRows), and the
// cell kernels with the row walk over them (CellKernels, RowWalk).
#include <memory>

#include "fusion/WarpBackend.h"
#include "fusion/cpu/BeamDirections.h"
#include "fusion/cpu/SimdLevel.h"

namespace tessera {

namespace cpu {
class WorkerPool;
}  // namespace cpu

struct CpuWarpOptions {
  int thread_count = 0;            // 0: std::thread::hardware_concurrency(); 1: the caller only
  int rows_per_task = 8;           // rows a thread takes at a time (load balance vs. overhead)
  double near_radius_cells = 2.0;  // cells whose centre is closer (in cells) are supersampled
  // Cap of the supersampling lattice near the sensor: 8 x 8 points per cell; a finer
  // lattice barely changes the error against ExactOverlayWarp at a higher cost
  // (docs/warp.md).
  int max_samples_per_axis = 8;
  // The row kernels' instruction set: kBest picks the widest this CPU runs; naming a
  // level it lacks is an error (kEnvironment). Every level gives the same cells.
  cpu::SimdLevel simd = cpu::SimdLevel::kBest;
  // Direction tables by beam geometry, shared with the other warps that get the same
  // cache (fusion's lanes); null: a cache of this warp's own.
  std::shared_ptr<cpu::BeamDirectionCache> directions;
  Status validate() const;
};

class CpuWarp final : public WarpBackend {
 public:
  // Starts thread_count - 1 worker threads (the calling thread is the last one). With
  // invalid options no thread starts and warp() returns the validation error.
  explicit CpuWarp(CpuWarpOptions options = {});
  ~CpuWarp() override;
  CpuWarp(const CpuWarp&) = delete;
  CpuWarp& operator=(const CpuWarp&) = delete;

  std::string_view name() const override { return "cpu"; }
  Status warp(const PolarModel& model, const Pose2& T_world_sensor, GridPatch& out) override;
  // Only the candidate cells (the near disc and the star polygon, per row), as runs:
  // nothing else of `clip` is touched.
  Status warpSparse(const PolarModel& model, const Pose2& T_world_sensor, const CellBounds& clip, double cell_m,
                    SparsePatch& out) override;

  // Threads that share a warp (workers plus the caller).
  int threadCount() const;
  // The row kernels' level (options' simd, kBest resolved for this CPU).
  cpu::SimdLevel simdLevel() const { return simd_; }

 private:
  struct Scan;
  // Both outputs: exactly one of dense (its region is the clip) and sparse is set.
  Status run(const PolarModel& model, const Pose2& T_world_sensor, const CellBounds& clip, double cell_m,
             GridPatch* dense, SparsePatch* sparse);
  CpuWarpOptions options_;
  cpu::SimdLevel simd_;
  std::shared_ptr<cpu::BeamDirectionCache> directions_;
  std::unique_ptr<cpu::WorkerPool> pool_;
  std::unique_ptr<Scan> scan_;  // per-scan tables, kept to reuse their memory
};

}  // namespace tessera
