#include "bench/WarpBenchmark.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <sstream>

#include "bench/BenchClock.h"
#include "bench/ResidentBatchBenchmark.h"
#include "bench/SampleStatistics.h"
#include "components/CarmenLogReader.h"
#include "components/DiracModel.h"

namespace tessera {

namespace {

constexpr float kWarpClampLogOdds = 7.0f;  // GridFuserOptions' default

std::string TrimBlanks(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  const auto e = s.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

Error InvalidWarpOption(const std::string& message) { return MakeError(ErrorKind::kInvalidArgument, message); }

// One method's accumulators over all scans.
struct MethodAccumulator {
  std::string name;
  std::vector<double> times_ms;
  std::vector<double> cpu_ms;  // process CPU time of the same section (all threads)
  double err_sum = 0.0, err_max = 0.0;
  int64_t err_cells = 0;
  double far_err_sum = 0.0;  // cells at least 3 m from the sensor
  int64_t far_err_cells = 0;
  const GridPatch* update = nullptr;  // this scan's update (dense, for the errors)
};

// Tessera's backends: what they wrote and where they fuse it.
struct BackendRun {
  std::unique_ptr<WarpBackend> backend;
  SparsePatch sparse;
  GridPatch patch;
  std::unique_ptr<WorldGrid> world;
};

WarpMethodRow Summarise(const MethodAccumulator& a) {
  WarpMethodRow r;
  r.name = a.name;
  r.mean_abs_err = a.err_cells > 0 ? a.err_sum / static_cast<double>(a.err_cells) : 0.0;
  r.max_abs_err = a.err_max;
  r.median_ms = Percentile(a.times_ms, 0.5);
  r.p90_ms = Percentile(a.times_ms, 0.9);
  r.median_cpu_ms = Percentile(a.cpu_ms, 0.5);
  r.far_mean_abs_err = a.far_err_cells > 0 ? a.far_err_sum / static_cast<double>(a.far_err_cells) : 0.0;
  return r;
}

// The mean of the samples of whole groups of `n` (a last, shorter group left out), as
// the resident batches amortise theirs.
double WholeGroupsMean(const std::vector<double>& v, size_t n) {
  const size_t whole = v.size() / n * n;
  if (whole == 0) return 0.0;
  double sum = 0.0;
  for (size_t k = 0; k < whole; ++k) sum += v[k];
  return sum / static_cast<double>(whole);
}

// Errors against the reference over the cells any method touched.
void AccumulateErrors(std::vector<MethodAccumulator>& methods, const CellBounds& grid, const Pose2& T, double cell_m,
                      std::vector<uint8_t>& touched) {
  const int64_t gw = grid.max_x - grid.min_x, gh = grid.max_y - grid.min_y;
  const std::vector<float>& ref = methods[0].update->values;
  std::fill(touched.begin(), touched.end(), uint8_t{0});
  for (const MethodAccumulator& m : methods)
    for (size_t k = 0; k < touched.size(); ++k) touched[k] |= m.update->values[k] != 0.0f;
  // Cells at 3 m or more: away from where line drawing overcounts (docs/warp.md).
  std::vector<uint8_t> far(touched.size());
  for (int64_t gy = 0; gy < gh; ++gy)
    for (int64_t gx = 0; gx < gw; ++gx) {
      const double ex = (grid.min_x + gx + 0.5) * cell_m - T.x_m, ey = (grid.min_y + gy + 0.5) * cell_m - T.y_m;
      far[static_cast<size_t>(gy * gw + gx)] = ex * ex + ey * ey >= 9.0;
    }
  for (MethodAccumulator& m : methods) {
    for (size_t k = 0; k < touched.size(); ++k) {
      if (!touched[k]) continue;
      const double d = std::abs(static_cast<double>(m.update->values[k]) - ref[k]);
      m.err_sum += d;
      m.err_max = std::max(m.err_max, d);
      ++m.err_cells;
      if (far[k]) m.far_err_sum += d, ++m.far_err_cells;
    }
  }
}

// Exact first, as the reference, then the listed backends.
Expected<std::vector<BackendRun>> MakeBackends(const WarpBenchmarkOptions& o, std::vector<MethodAccumulator>& methods) {
  std::vector<BackendRun> runs;
  auto exact = MakeWarpBackend(WarpBackendKind::kExact);
  if (!exact) return MakeError(ErrorKind::kEnvironment, exact.error().ToString());
  runs.push_back({std::move(*exact), {}, {}, nullptr});
  methods.emplace_back().name = "exact";
  for (WarpBackendKind k : o.backends) {
    if (k == WarpBackendKind::kExact) continue;
    WarpBackendSettings settings;
    settings.cpu_simd = o.cpu_simd;
    auto b = MakeWarpBackend(k, settings);
    if (!b) {
      if (o.skip_unavailable) {
        std::fprintf(stderr, "tessera bench warp: skipping '%s': %s\n", std::string(ToString(k)).c_str(),
                     b.error().ToString().c_str());
        continue;
      }
      return MakeError(ErrorKind::kEnvironment, "backend '" + std::string(ToString(k)) + "': " + b.error().ToString());
    }
    runs.push_back({std::move(*b), {}, {}, nullptr});
    methods.emplace_back().name = std::string(ToString(k));
  }
  for (BackendRun& r : runs) r.world = std::make_unique<WorldGrid>(o.cell_m);
  return runs;
}

}  // namespace

int64_t WarpBenchmarkOptions::widthCells() const { return std::llround(width_m / cell_m); }
int64_t WarpBenchmarkOptions::heightCells() const { return std::llround(height_m / cell_m); }

Status WarpBenchmarkOptions::validate() const {
  if (scans < 1) return InvalidWarpOption("--scans: must be >= 1");
  if (!(cell_m >= 0.005 && cell_m <= 10.0)) return InvalidWarpOption("--cell-m: must be in [0.005, 10] m");
  const int64_t gw = widthCells(), gh = heightCells();
  if (gw < 1 || gh < 1 || static_cast<double>(gw) * static_cast<double>(gh) > 64e6)
    return InvalidWarpOption("--grid-m: the grid must have between 1 and 64 million cells");
  if (batch < 0 || batch > 10000) return InvalidWarpOption("--batch: must be in 0..10000");
  if (batch > scans) return InvalidWarpOption("--batch: must be at most --scans");
  return OkStatus();
}

Status ParseGridExtent(const std::string& text, WarpBenchmarkOptions& o) {
  const auto x = text.find('x');
  if (x == std::string::npos) return InvalidWarpOption("expected WxH in metres, e.g. 60x30");
  const std::string ws = text.substr(0, x), hs = text.substr(x + 1);
  char* end = nullptr;
  const double w = std::strtod(ws.c_str(), &end);
  const bool w_ok = !ws.empty() && end == ws.c_str() + ws.size();
  const double h = std::strtod(hs.c_str(), &end);
  const bool h_ok = !hs.empty() && end == hs.c_str() + hs.size();
  if (!w_ok || !h_ok || !(w > 0.0 && h > 0.0)) return InvalidWarpOption("'" + text + "' is not WxH in metres, e.g. 60x30");
  o.width_m = w;
  o.height_m = h;
  return OkStatus();
}

Status ParseBackendList(const std::string& text, WarpBenchmarkOptions& o) {
  std::vector<std::string> names;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');)
    if (item = TrimBlanks(item); !item.empty()) names.push_back(item);
  if (names.empty()) return InvalidWarpOption("name at least one backend, or 'all'");
  o.backends.clear();
  o.skip_unavailable = names.size() == 1 && names[0] == "all";
  if (o.skip_unavailable) {
    o.backends = AllWarpBackendKinds();
    return OkStatus();
  }
  for (const std::string& n : names) {
    auto k = ParseWarpBackendKind(n);
    if (!k) return InvalidWarpOption(k.error().message);
    if (std::find(o.backends.begin(), o.backends.end(), *k) == o.backends.end()) o.backends.push_back(*k);
  }
  return OkStatus();
}

Expected<WarpBenchmarkResult> RunWarpBenchmark(const WarpBenchmarkOptions& o,
                                               std::vector<std::unique_ptr<WarpComparator>> comparators) {
  if (auto s = o.validate(); !s) return s.error();
  const int64_t gw = o.widthCells(), gh = o.heightCells();
  std::vector<MethodAccumulator> methods;
  auto backends = MakeBackends(o, methods);
  if (!backends) return backends.error();
  const size_t n_backends = backends->size();
  for (const auto& c : comparators) methods.emplace_back().name = c->name();
  const bool exact_listed = std::find(o.backends.begin(), o.backends.end(), WarpBackendKind::kExact) != o.backends.end();

  auto reader = CarmenLogReader::Open(o.log_path);
  if (!reader) return InvalidWarpOption("--log: " + reader.error().ToString());

  std::vector<double> exact_warm_ms;
  std::vector<uint8_t> touched(static_cast<size_t>(gw * gh));
  WarpBenchmarkResult result;
  while (result.scans < o.scans) {
    std::optional<CarmenScan> cs = reader->nextScan();
    if (!cs) break;
    const LaserScan& scan = cs->scan;
    auto model = BuildDiracModel(scan, DiracModelOptions{});
    if (!model) {
      std::fprintf(stderr, "tessera bench warp: line %lld skipped: %s\n", static_cast<long long>(cs->line_number),
                   model.error().ToString().c_str());
      continue;
    }
    const Pose2 T = scan.T_world_vehicle * scan.T_vehicle_sensor;
    const int64_t min_x = static_cast<int64_t>(std::floor(T.x_m / o.cell_m)) - gw / 2;
    const int64_t min_y = static_cast<int64_t>(std::floor(T.y_m / o.cell_m)) - gh / 2;
    const CellBounds grid{min_x, min_y, min_x + gw, min_y + gh};

    for (size_t m = 0; m < n_backends; ++m) {
      BackendRun& r = (*backends)[m];
      const int64_t t0 = BenchMonotonicNs(), c0 = ProcessCpuNs();
      if (auto s = r.backend->warpSparse(*model, T, grid, o.cell_m, r.sparse); !s)
        return MakeError(ErrorKind::kEnvironment, methods[m].name + ": " + s.error().ToString());
      r.world->addRuns(r.sparse.runs.data(), r.sparse.runs.size(), r.sparse.values.data(), kWarpClampLogOdds);
      methods[m].times_ms.push_back(MsSince(t0));
      methods[m].cpu_ms.push_back(CpuMsSince(c0));
      r.patch.reset(grid, o.cell_m);  // untimed: the dense form, for the errors
      r.sparse.toDense(r.patch);
      methods[m].update = &r.patch;
    }
    {
      // Exact again at the same pose: a cache hit, the cost of applying stored weights.
      GridPatch again;
      again.reset(grid, o.cell_m);
      const int64_t t0 = BenchMonotonicNs();
      if (auto s = (*backends)[0].backend->warp(*model, T, again); !s)
        return MakeError(ErrorKind::kEnvironment, "exact: " + s.error().ToString());
      exact_warm_ms.push_back(MsSince(t0));
    }
    for (size_t c = 0; c < comparators.size(); ++c) {
      MethodAccumulator& a = methods[n_backends + c];
      comparators[c]->prepare(scan, *model, T, grid, o.cell_m);
      const int64_t t0 = BenchMonotonicNs(), c0 = ProcessCpuNs();
      comparators[c]->warpAndFuse(*model);
      a.times_ms.push_back(MsSince(t0));
      a.cpu_ms.push_back(CpuMsSince(c0));
      a.update = &comparators[c]->update();
    }
    AccumulateErrors(methods, grid, T, o.cell_m, touched);
    ++result.scans;
  }
  if (result.scans == 0) return result;

  for (size_t m = 0; m < methods.size(); ++m) {
    if (m == 0 && !exact_listed) continue;
    WarpMethodRow row = Summarise(methods[m]);
    if (o.batch > 0) {
      row.batch = o.batch;
      auto kind = ParseWarpBackendKind(row.name);
      if (kind && IsGlBackend(*kind)) {
        auto batches = RunResidentBatches(o, *kind, GlGridClamp::kPerModel);
        if (!batches) return batches.error();
        auto unclamped = RunResidentBatches(o, *kind, GlGridClamp::kNone);
        if (!unclamped) return unclamped.error();
        row.per_model_ms = batches->per_model_ms;
        row.per_model_ms_unclamped = unclamped->per_model_ms;
        row.readback_chunks_per_batch = batches->chunks_per_batch_mean;
        if (*kind == WarpBackendKind::kGl)  // gl-texture draws a model at a time, either kernel
          row.batch_kernel = batches->kernel == GlBatchKernel::kCompute ? "compute" : "fragment";
      } else {
        row.per_model_ms = WholeGroupsMean(methods[m].times_ms, static_cast<size_t>(o.batch));
        row.per_model_ms_unclamped = row.per_model_ms;  // the cpu path's add clamps as it goes
      }
    }
    result.rows.push_back(row);
  }
  result.error_cells = methods[0].err_cells;
  result.far_error_cells = methods[0].far_err_cells;
  result.exact_cached_median_ms = Percentile(exact_warm_ms, 0.5);
  result.exact_cached_p90_ms = Percentile(exact_warm_ms, 0.9);
  for (const auto& c : comparators) result.comparator_summaries.push_back(c->summary(result.scans));
  return result;
}

}  // namespace tessera
