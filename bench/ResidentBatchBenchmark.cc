#include "bench/ResidentBatchBenchmark.h"

#include <cmath>
#include <cstdlib>
#include <optional>
#include <set>
#include <utility>

#include "bench/BenchClock.h"
#include "components/CarmenLogReader.h"
#include "components/DiracModel.h"
#include "core/WorldGrid.h"

namespace tessera {

namespace {

constexpr float kGridClampLogOdds = 7.0f;  // GridFuserOptions' default

struct OwnedPosedModel {
  PolarModel model;
  Pose2 T_world_sensor;
};

// The grid centred on the sensor (to the cell), as RunWarpBenchmark places its grid.
CellBounds GridAround(const Pose2& T, const WarpBenchmarkOptions& o) {
  const int64_t gw = o.widthCells(), gh = o.heightCells();
  const int64_t min_x = static_cast<int64_t>(std::floor(T.x_m / o.cell_m)) - gw / 2;
  const int64_t min_y = static_cast<int64_t>(std::floor(T.y_m / o.cell_m)) - gh / 2;
  return {min_x, min_y, min_x + gw, min_y + gh};
}

// Floor division for negative cell indices too.
int64_t ChunkOf(int64_t cell) {
  const int64_t n = WorldGrid::kChunkCells;
  return cell >= 0 ? cell / n : -((-cell + n - 1) / n);
}

}  // namespace

Expected<ResidentBatchResult> RunResidentBatches(const WarpBenchmarkOptions& o, WarpBackendKind kind,
                                                 GlGridClamp clamp) {
  if (!IsGlBackend(kind))
    return MakeError(ErrorKind::kInvalidArgument, "--batch: '" + std::string(ToString(kind)) + "' keeps no grid on the GPU");
  if (o.batch < 1) return MakeError(ErrorKind::kInvalidArgument, "--batch: must be >= 1");
  if (auto s = o.validate(); !s) return s.error();
  GlWarpOptions gl_options;
  gl_options.filter = kind == WarpBackendKind::kGl ? GlFilter::kBox : GlFilter::kTexture;
  gl_options.grid_clamp = clamp;
  gl_options.clamp_log_odds = kGridClampLogOdds;
  gl_options.batch_kernel = o.gl_batch_kernel;
  auto gl = GlWarp::Create(EglContextOptions{}, gl_options);
  if (!gl) return MakeError(ErrorKind::kEnvironment, std::string(ToString(kind)) + ": " + gl.error().ToString());
  GlWarp& warp = **gl;
  const GlBatchKernel kernel = warp.batchKernel();
  auto reader = CarmenLogReader::Open(o.log_path);
  if (!reader) return MakeError(ErrorKind::kInvalidArgument, "--log: " + reader.error().ToString());

  ResidentBatchResult result;
  int64_t timed_ns = 0, timed_cpu_ns = 0;
  int64_t timed_models = 0;
  double chunks_sum = 0.0;
  std::optional<CellBounds> grid;
  std::vector<OwnedPosedModel> batch;
  batch.reserve(static_cast<size_t>(o.batch));
  std::vector<GlPosedModel> posed;
  std::set<std::pair<int64_t, int64_t>> chunks;
  std::vector<CellBounds> regions;
  int scans = 0;
  const auto fail = [&](const Error& e) {
    return MakeError(ErrorKind::kEnvironment, std::string(ToString(kind)) + ": " + e.ToString());
  };
  // The last batch's chunks, collected (their copy ran behind this batch's draws).
  const auto collect = [&]() -> Status {
    if (!warp.readBackPending()) return OkStatus();
    auto got = warp.finishReadBack();
    if (!got) return got.error();
    return OkStatus();
  };
  while (scans < o.scans) {
    batch.clear();
    while (scans < o.scans && static_cast<int>(batch.size()) < o.batch) {
      std::optional<CarmenScan> cs = reader->nextScan();
      if (!cs) break;
      auto model = BuildDiracModel(cs->scan, DiracModelOptions{});
      if (!model) continue;  // RunWarpBenchmark says which lines it skipped
      batch.push_back({std::move(*model), cs->scan.T_world_vehicle * cs->scan.T_vehicle_sensor});
      ++scans;
    }
    if (static_cast<int>(batch.size()) < o.batch) break;  // the log ended mid-batch
    const Pose2& first = batch.front().T_world_sensor;
    const int64_t cx = static_cast<int64_t>(std::floor(first.x_m / o.cell_m));
    const int64_t cy = static_cast<int64_t>(std::floor(first.y_m / o.cell_m));
    if (!grid || std::llabs(cx - (grid->min_x + grid->max_x) / 2) > o.widthCells() / 4 ||
        std::llabs(cy - (grid->min_y + grid->max_y) / 2) > o.heightCells() / 4) {
      {  // the old grid's last read-back belongs to the timed batches
        const int64_t t0 = BenchMonotonicNs(), c0 = ProcessCpuNs();
        if (auto s = collect(); !s) return fail(s.error());
        timed_ns += BenchMonotonicNs() - t0, timed_cpu_ns += ProcessCpuNs() - c0;
      }
      grid = GridAround(first, o);  // untimed: placing the grid again
      if (auto s = warp.setGrid(*grid, o.cell_m); !s) return fail(s.error());
      if (auto s = warp.finish(); !s) return fail(s.error());
      ++result.grid_placements;
    }
    posed.clear();
    for (const OwnedPosedModel& m : batch) posed.push_back({&m.model, m.T_world_sensor});
    if (result.batches == 0) {
      // Untimed warm-up, the first batch once: drivers compile shaders at their first
      // draw (llvmpipe does) and the batch's array texture is allocated at its first use.
      auto warm = warp.accumulateBatch(posed);
      if (!warm) return fail(warm.error());
      if (auto s = warp.startReadBack(std::vector<CellBounds>{*grid}); !s) return fail(s.error());
      if (auto s = collect(); !s) return fail(s.error());
      if (auto s = warp.clearGrid(); !s) return fail(s.error());
      if (auto s = warp.finish(); !s) return fail(s.error());
    }
    const int64_t t0 = BenchMonotonicNs(), c0 = ProcessCpuNs();
    auto changed = warp.accumulateBatch(posed);
    if (!changed) return fail(changed.error());
    chunks.clear();
    for (const CellBounds& c : *changed) {
      if (c.empty()) continue;
      for (int64_t y = ChunkOf(c.min_y); y <= ChunkOf(c.max_y - 1); ++y)
        for (int64_t x = ChunkOf(c.min_x); x <= ChunkOf(c.max_x - 1); ++x) chunks.insert({x, y});
    }
    const int64_t n = WorldGrid::kChunkCells;
    regions.clear();
    for (const auto& [x, y] : chunks)
      if (const CellBounds part = Intersect({x * n, y * n, (x + 1) * n, (y + 1) * n}, *grid); !part.empty())
        regions.push_back(part);
    // The previous batch's copy ran behind this batch's draws; then this batch's starts.
    if (auto s = collect(); !s) return fail(s.error());
    if (auto s = warp.startReadBack(regions); !s) return fail(s.error());
    timed_ns += BenchMonotonicNs() - t0, timed_cpu_ns += ProcessCpuNs() - c0;
    timed_models += o.batch;
    chunks_sum += static_cast<double>(regions.size());
    ++result.batches;
  }
  {
    const int64_t t0 = BenchMonotonicNs(), c0 = ProcessCpuNs();
    if (auto s = collect(); !s) return fail(s.error());
    timed_ns += BenchMonotonicNs() - t0, timed_cpu_ns += ProcessCpuNs() - c0;
  }
  result.kernel = kernel;
  if (result.batches == 0) return result;
  result.per_model_ms = static_cast<double>(timed_ns) * 1e-6 / static_cast<double>(timed_models);
  result.cpu_ms_per_model = static_cast<double>(timed_cpu_ns) * 1e-6 / static_cast<double>(timed_models);
  result.chunks_per_batch_mean = chunks_sum / result.batches;
  return result;
}

}  // namespace tessera
