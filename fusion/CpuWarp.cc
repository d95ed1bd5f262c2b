#include "fusion/CpuWarp.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "fusion/ModelFootprint.h"
#include "fusion/cpu/BeamCopy.h"
#include "fusion/cpu/BeamTables.h"
#include "fusion/cpu/CandidateRows.h"
#include "fusion/cpu/CellKernels.h"
#include "fusion/cpu/CellScale.h"
#include "fusion/cpu/RowFrame.h"
#include "fusion/cpu/RowWalk.h"
#include "fusion/cpu/StarPolygon.h"
#include "fusion/cpu/WorkerPool.h"
#include "fusion/cpu/ZeroRadii.h"

namespace tessera {
namespace {

// Radial cells of each beam worth copying for `region`: a beam with no return keeps its
// no-impact value out to the maximum range, far past a grid of tens of metres. Cells
// (and near-cell samples) of the window lie within its farthest corner plus a cell; two
// more radial cells for the box.
int CopyLimit(const CellBounds& region, const Pose2& T_world_sensor, const RadialGeometry& rg, double cell_m) {
  double corner2 = 0.0;
  for (const int64_t cx : {region.min_x, region.max_x})
    for (const int64_t cy : {region.min_y, region.max_y}) {
      const double ddx = static_cast<double>(cx) * cell_m - T_world_sensor.x_m;
      const double ddy = static_cast<double>(cy) * cell_m - T_world_sensor.y_m;
      corner2 = std::max(corner2, ddx * ddx + ddy * ddy);
    }
  const double reachable = std::ceil(std::max(0.0, std::sqrt(corner2) + 2.0 * cell_m - rg.first_range_m) / rg.cell_m) + 2.0;
  return static_cast<int>(std::min(reachable, static_cast<double>(rg.cell_count)));
}

// Every row of the window: candidate cells walked, the rest 0.
void WriteDense(cpu::WorkerPool& pool, const cpu::CandidateRows& candidates, const cpu::RowWalk& walk,
                int64_t rows, int64_t per, int64_t w, GridPatch& out) {
  const int64_t blocks = (rows + per - 1) / per;
  pool.run(blocks, [&](int64_t task) {
    std::vector<cpu::Range> ranges;
    std::vector<double> xs;
    ranges.reserve(16);
    xs.reserve(64);
    const int64_t end = std::min(rows, (task + 1) * per);
    for (int64_t r = task * per; r < end; ++r) {
      float* row = out.values.data() + r * w;
      candidates.ranges(r, ranges, xs);
      int64_t done = 0;  // cells [0, done) are written
      for (const cpu::Range& range : ranges) {
        std::fill(row + done, row + range[0], 0.0f);
        walk.fill(r, range[0], range[1], row + range[0]);
        done = range[1];
      }
      std::fill(row + done, row + w, 0.0f);
    }
  });
}

// Sparse, in two passes over row blocks: the candidate ranges of every row (kept per
// row), then, with the runs laid out from them, every row's cells written straight
// into the output. row_ranges is the buffer, kept across warps.
void WriteSparse(cpu::WorkerPool& pool, const cpu::CandidateRows& candidates, const cpu::RowWalk& walk,
                 const CellBounds& region, int64_t per, std::vector<std::vector<cpu::Range>>& row_ranges,
                 SparsePatch& out) {
  const int64_t rows = region.max_y - region.min_y;
  const int64_t blocks = (rows + per - 1) / per;
  row_ranges.resize(static_cast<size_t>(rows));
  pool.run(blocks, [&](int64_t task) {
    std::vector<double> xs;
    xs.reserve(64);
    const int64_t end = std::min(rows, (task + 1) * per);
    for (int64_t r = task * per; r < end; ++r) candidates.ranges(r, row_ranges[static_cast<size_t>(r)], xs);
  });
  size_t total = 0;
  for (int64_t r = 0; r < rows; ++r)
    for (const cpu::Range& range : row_ranges[static_cast<size_t>(r)]) {
      out.runs.push_back({region.min_y + r, region.min_x + range[0], region.min_x + range[1], total});
      total += static_cast<size_t>(range[1] - range[0]);
    }
  out.values.resize(total);
  // Row r's first run, so that a task finds where its rows' values go.
  std::vector<size_t> first_run(static_cast<size_t>(rows) + 1, 0);
  for (int64_t r = 0; r < rows; ++r)
    first_run[static_cast<size_t>(r) + 1] = first_run[static_cast<size_t>(r)] + row_ranges[static_cast<size_t>(r)].size();
  pool.run(blocks, [&](int64_t task) {
    const int64_t end = std::min(rows, (task + 1) * per);
    for (int64_t r = task * per; r < end; ++r) {
      const CellRun* run = out.runs.data() + first_run[static_cast<size_t>(r)];
      for (const cpu::Range& range : row_ranges[static_cast<size_t>(r)]) {
        walk.fill(r, range[0], range[1], out.values.data() + run->offset);
        ++run;
      }
    }
  });
}

}  // namespace

Status CpuWarpOptions::validate() const {
  if (thread_count < 0 || thread_count > 256)
    return MakeError(ErrorKind::kInvalidArgument, "thread_count must be in 0..256 (0: one per hardware thread)");
  if (rows_per_task < 1 || rows_per_task > 65536)
    return MakeError(ErrorKind::kInvalidArgument, "rows_per_task must be in 1..65536");
  if (!(near_radius_cells >= 0.0) || near_radius_cells > 64.0)
    return MakeError(ErrorKind::kInvalidArgument, "near_radius_cells must be in [0, 64]");
  if (max_samples_per_axis < 1 || max_samples_per_axis > 256)
    return MakeError(ErrorKind::kInvalidArgument, "max_samples_per_axis must be in 1..256");
  if (!cpu::SimdLevelSupported(simd))
    return MakeError(ErrorKind::kEnvironment,
                     "this CPU does not run the " + std::string(cpu::SimdLevelName(simd)) + " row kernels");
  return OkStatus();
}

// What one warp precomputes, stage by stage; kept across warps to reuse the memory.
struct CpuWarp::Scan {
  cpu::BeamTables beams;
  cpu::BeamCopy copy;
  cpu::ZeroRadii zero;
  cpu::StarPolygon polygon;
  std::vector<std::vector<cpu::Range>> row_ranges;  // sparse output: candidate ranges per row
};

CpuWarp::CpuWarp(CpuWarpOptions options)
    : options_(options),
      simd_(cpu::ResolveSimdLevel(options.simd)),
      directions_(options.directions != nullptr ? options.directions : std::make_shared<cpu::BeamDirectionCache>(4)),
      scan_(std::make_unique<Scan>()) {
  if (!options_.validate()) return;
  int threads = options_.thread_count;
  if (threads == 0) threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  pool_ = std::make_unique<cpu::WorkerPool>(threads);
}

CpuWarp::~CpuWarp() = default;

int CpuWarp::threadCount() const { return pool_ ? pool_->size() : 0; }

Status CpuWarp::warp(const PolarModel& model, const Pose2& T_world_sensor, GridPatch& out) {
  if (!(out.cell_m > 0.0) || !std::isfinite(out.cell_m))
    return MakeError(ErrorKind::kInvalidArgument, "patch cell_m must be finite and > 0");
  if (!out.region.empty() && out.values.size() != static_cast<size_t>(out.width() * out.height()))
    return MakeError(ErrorKind::kInconsistent, "patch values do not match its region");
  return run(model, T_world_sensor, out.region, out.cell_m, &out, nullptr);
}

Status CpuWarp::warpSparse(const PolarModel& model, const Pose2& T_world_sensor, const CellBounds& clip, double cell_m,
                           SparsePatch& out) {
  out.clear(cell_m);
  if (!(cell_m > 0.0) || !std::isfinite(cell_m))
    return MakeError(ErrorKind::kInvalidArgument, "cell_m must be finite and > 0");
  return run(model, T_world_sensor, clip, cell_m, nullptr, &out);
}

Status CpuWarp::run(const PolarModel& model, const Pose2& T_world_sensor, const CellBounds& clip, double cell_m,
                    GridPatch* dense, SparsePatch* sparse) {
  if (auto s = options_.validate(); !s) return s;
  if (auto s = model.beams().validate(); !s) return s;
  if (auto s = model.radial().validate(); !s) return s;
  if (!T_world_sensor.isFinite()) return MakeError(ErrorKind::kInvalidArgument, "T_world_sensor is not finite");
  if (clip.empty()) {
    if (dense != nullptr) dense->values.clear();
    return OkStatus();
  }

  pool_->wake();  // a sleeping worker spins from now on: the task sets below follow within microseconds
  const BeamGeometry& g = model.beams();
  const RadialGeometry& rg = model.radial();
  Scan& sc = *scan_;
  cpu::BeamTables& beams = sc.beams;

  // 1. The beam tables: directions, extents, reach.
  beams.setGeometry(g, *directions_);
  beams.readExtents(model, *pool_);
  const cpu::CellScale scale = cpu::CellScale::Of(beams, rg, cell_m);
  const double reach_max = beams.computeReach(rg, scale.h);
  if (reach_max <= 0.0) {
    if (dense != nullptr) std::fill(dense->values.begin(), dense->values.end(), 0.0f);
    return OkStatus();
  }
  // 2. The window walked: all of a dense patch; for sparse output only the part of the
  // clip the sector can reach, so a large grid costs no more than a small one.
  const CellBounds region =
      dense != nullptr ? clip : Intersect(clip, SectorFootprint(g, reach_max, T_world_sensor, cell_m));
  if (region.empty()) return OkStatus();

  // 3. The beam copy and its prefix sums, on the workers, while the caller works out the
  // candidate region (which reads only the extents), then joins the copy.
  const int64_t copy_tasks =
      sc.copy.prepare(beams, scale, CopyLimit(region, T_world_sensor, rg, cell_m), rg.cell_count);
  const cpu::WorkerPool::Task copy_task = [&](int64_t task) { sc.copy.copyBeams(model, beams, task); };
  cpu::WorkerPool::TaskSet copying(*pool_, copy_tasks, copy_task);

  // 4. The candidate region: zero radii, the star polygon over them (slots too wide for
  // chords, or a polygon that would wrap a full turn, fall back to the clipped discs of
  // radius max(rho1, near radius) and of the largest reach).
  const double near_r = options_.near_radius_cells * cell_m;
  sc.zero.build(beams, scale, near_r);
  const double mid = 0.5 * (g.first_angle_rad + g.angleOf(beams.count - 1));
  const Pose2 T_world_fov = T_world_sensor * Pose2{0.0, 0.0, mid};
  const cpu::RowFrame frame = cpu::RowFrame::Of(T_world_fov.inverse(), region, cell_m);
  const bool use_polygon = !beams.wraps() && beams.inc <= 0.2 &&
                           (beams.count + 2 * sc.zero.extra_slots) * beams.inc < 2.0 * M_PI - 1e-9;
  sc.polygon.clear();
  if (use_polygon) sc.polygon.build(beams, sc.zero, T_world_fov, region, cell_m, options_.rows_per_task);
  // (With the polygon the near disc is only the supersampled cells': the zero radii
  // already bound the cells nearer than rho1.)
  const double fov = (beams.count - 1) * beams.inc + 2.0 * beams.half_width;
  const double near_clip_r = (use_polygon ? near_r : std::max(scale.rho1, near_r)) + 2.0 * cell_m;
  const cpu::CandidateRows candidates(frame, fov, near_clip_r, use_polygon ? &sc.polygon : nullptr,
                                      reach_max + cell_m);
  copying.wait();
  sc.copy.sumColumns(beams.count);

  // 5. The cells: each row's candidates walked with the cell kernels.
  const cpu::CellKernels kernels(beams, sc.copy, scale, frame.ex, frame.ey, options_.max_samples_per_axis);
  const cpu::RowWalk walk(kernels, frame, sc.zero.zero_r2.data(), near_r, beams, sc.copy, simd_);
  const int64_t rows = frame.rows(), per = options_.rows_per_task;
  if (dense != nullptr) {
    WriteDense(*pool_, candidates, walk, rows, per, frame.width, *dense);
    return OkStatus();
  }
  WriteSparse(*pool_, candidates, walk, region, per, sc.row_ranges, *sparse);
  return OkStatus();
}

}  // namespace tessera
