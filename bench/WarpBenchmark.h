#pragma once
// `bench warp`: paper 000's Table I on real scans. Every requested backend and the
// outside comparators warp the same scans in one process; errors are |delta log-odds|
// per cell against the exact map overlay, times are warp plus fusion per scan.
// Figures: docs/warp.md.
//
// Definitions:
//   - Grid: width_m x height_m at cell_m, world-aligned, placed for each scan so that
//     the sensor is at its centre (to the cell).
//   - Error cells: per scan, every cell that any method (exact included) gave a
//     non-zero value; mean and max over all scans' such cells. Errors compare one
//     scan's update (not the fused grid).
//   - Time per scan: the method's warp into the grid plus fusion. For Tessera's
//     backends that is the fusion service's own path (GridFuser): warpSparse() with
//     the grid as the clip (the backend writes only the cells it may touch, as row
//     runs) and WorldGrid::addRuns into one persistent world-aligned sparse grid with
//     clamping to +-7 (GridFuserOptions' default), so a larger grid costs more only
//     where a scan informs more cells. For a comparator, its warpAndFuse()
//     (bench/WarpComparator.h). For exact the time is a weight-cache miss (every scan
//     has a new pose), the cost a moving sensor pays.
//   - median_cpu_ms (beside median_ms and p90_ms): the process CPU time of the same
//     section, all threads (the cpu backend's pool, llvmpipe's threads): what the work
//     costs whatever else the machine runs.
#include <memory>
#include <string>
#include <vector>

#include "bench/WarpComparator.h"
#include "core/Expected.h"
#include "fusion/GlWarp.h"
#include "fusion/WarpBackendFactory.h"
#include "fusion/cpu/SimdLevel.h"

namespace tessera {

struct WarpBenchmarkOptions {
  std::string log_path;
  std::vector<WarpBackendKind> backends;  // exact runs in any case, as the reference
  bool skip_unavailable = false;          // 'all': leave out a backend that cannot start
  int scans = 20;                         // from the start of the log
  double width_m = 60.0, height_m = 30.0;
  double cell_m = 0.05;
  cpu::SimdLevel cpu_simd = cpu::SimdLevel::kBest;  // the cpu backend's row kernels
  // 0: off. N: every row also gets per_model_ms, the amortised cost of one model in
  // batches of N: for gl and gl-texture into the grid kept on the GPU with the changed
  // chunks read back (bench/ResidentBatchBenchmark.h); for the others, which add each
  // model as they warp it, the mean time a scan over whole groups of N scans.
  int batch = 0;
  // With batch > 0, the gl kinds' kernel for batches clamped after every model.
  GlBatchKernel gl_batch_kernel = GlBatchKernel::kAuto;
  int64_t widthCells() const;
  int64_t heightCells() const;
  Status validate() const;  // message names the option: "--scans: ..."
};

// "WxH" in metres, e.g. "60x30".
Status ParseGridExtent(const std::string& text, WarpBenchmarkOptions& o);
// Comma-separated backend names or "all" (which also sets skip_unavailable).
Status ParseBackendList(const std::string& text, WarpBenchmarkOptions& o);

struct WarpMethodRow {
  std::string name;
  double mean_abs_err = 0.0, max_abs_err = 0.0;
  double median_ms = 0.0, p90_ms = 0.0, median_cpu_ms = 0.0;
  double far_mean_abs_err = 0.0;  // cells at least 3 m from the sensor
  // With WarpBenchmarkOptions::batch > 0 (0 otherwise):
  int batch = 0;
  double per_model_ms = 0.0;               // gl kinds: clamped after every model, as fusion
  double per_model_ms_unclamped = 0.0;     // gl kinds: the same without the clamp's draws (else per_model_ms)
  double readback_chunks_per_batch = 0.0;  // gl kinds: chunks read back per batch (else 0)
  std::string batch_kernel;                // gl: "fragment" or "compute" (GlBatchKernel, resolved); else empty
};

struct WarpBenchmarkResult {
  int scans = 0;                   // 0: the log had no usable scan
  std::vector<WarpMethodRow> rows; // exact only when listed, then backends, then comparators
  int64_t error_cells = 0, far_error_cells = 0;
  double exact_cached_median_ms = 0.0, exact_cached_p90_ms = 0.0;  // weights cached: same pose again
  std::vector<std::string> comparator_summaries;
};

// Errors: kInvalidArgument for an option ("--log: why"), kEnvironment for a backend
// ("<backend>: why"); the result has scans == 0 when the log had no usable scan. Scans the model rejects are skipped
// with a line on stderr, as are unavailable backends under skip_unavailable.
Expected<WarpBenchmarkResult> RunWarpBenchmark(const WarpBenchmarkOptions& o,
                                               std::vector<std::unique_ptr<WarpComparator>> comparators);

}  // namespace tessera
