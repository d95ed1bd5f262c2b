// `tessera bench wavelet`: the memory of the wavelet world map (paper 001, §V "about
// 91% saved in 2D") on a whole real log. See docs/wavelet.md.
//
// Definitions:
//   - Scans: every FLASER / ROBOTLASER1 scan of --log, BuildDiracModel with default
//     options (no-return beams discarded: unknown, as the paper does), posed at
//     T_world_vehicle * T_vehicle_sensor.
//   - Dense reference: a WorldGrid at --cell-m; each scan adds the model's value at
//     every cell centre (PolarFootprint::valueAt, point sampling), new = clamp(old + u,
//     +-7) where u != 0 (WorldGrid::add). Cells are visited in 16 x 16 tiles of the
//     scan's footprint and a tile PolarFootprint::classify calls kZero is skipped.
//   - cells_dense / bytes_dense: the bounding box of the observed cells (any cell that
//     ever got u != 0), times 4 bytes (one float per cell): the paper's comparison ("an
//     OG of the size of the bounding box of all the range measurements").
//   - Wavelet map: --method lazy (default): WaveletMap::rasterize with Algorithm 2 and
//     the same clamp, straight from the polar model; --method patch: the dense patch
//     delta path, addPatch of (clamped_new - old) per cell of the scan's footprint, old
//     and new taken from the dense reference; --method fuse: fusePatch (clamped in the
//     tree) of the scan's point-sampled update u over the footprint.
//   - bytes_wavelet: WaveletMap::bytesUsed() after compact() (pools with no slack);
//     bytes_wavelet_before_compact is the same before it.
//   - insert_ms_median: median over scans of the wavelet insert alone;
//     dense_insert_ms_median the same for the dense reference.
//   - query_ns_median: WaveletMap::cell on uniformly random cells of the bounding box
//     (fixed seed), timed in batches of 1000, median over batches, per query.
//   - max_abs_diff: max over every cell of the bounding box of |wavelet - dense|, unknown
//     dense cells counting as 0; observed_mismatch counts cells whose observed flag
//     differs from "dense cell is not NaN".
//   - --compress T1,T2,...: after the lossless numbers, a copy of the final map (through
//     serialize/Deserialize) per threshold, compress(T), compact(): its bytes, saving,
//     max |diff| against the dense map and compress()'s error bound ("compressed").
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "app/Commands.h"
#include "components/CarmenLogReader.h"
#include "components/DiracModel.h"
#include "core/WorldGrid.h"
#include "gateway/WaveletMap.h"

namespace tessera {

namespace {

struct BenchWaveletCliOptions {
  std::string log;
  double cell_m = 0.05;
  std::string json;
  std::string method = "lazy";
  std::vector<float> compress;
};

constexpr float kClampLogOdds = 7.0f;
constexpr int64_t kTile = 16;  // divides WorldGrid::kChunkCells

std::string Trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  const auto e = s.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

std::string MachineDescription() {
  std::ifstream in("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) model = Trim(line.substr(colon + 1));
      break;
    }
  cpu_set_t set;
  CPU_ZERO(&set);
  const int n = sched_getaffinity(0, sizeof set, &set) == 0 ? CPU_COUNT(&set) : static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN));
  return model + ", nproc " + std::to_string(n);
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double MsBetween(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// Running bounding box of observed cells.
struct Bbox {
  CellBounds b{INT64_MAX, INT64_MAX, INT64_MIN, INT64_MIN};
  void add(int64_t x, int64_t y) {
    b.min_x = std::min(b.min_x, x), b.min_y = std::min(b.min_y, y);
    b.max_x = std::max(b.max_x, x + 1), b.max_y = std::max(b.max_y, y + 1);
  }
  bool empty() const { return b.max_x <= b.min_x; }
};

enum class Method { kLazy, kPatch, kFuse };

// Fuses one scan into the dense reference; for kPatch also writes (clamped_new - old),
// for kFuse the update u, for every cell of `bounds` into `patch` (row-major).
void FuseDense(const PolarFootprint& fp, const CellBounds& bounds, double cell_m, WorldGrid& dense, Bbox& bbox,
               Method method, std::vector<float>& patch) {
  std::vector<float>* out = method == Method::kLazy ? nullptr : &patch;
  const int64_t w = bounds.max_x - bounds.min_x;
  if (out != nullptr) out->assign(static_cast<size_t>(w * (bounds.max_y - bounds.min_y)), 0.0f);
  // Tiles aligned to the world (and so to the dense chunks).
  const int64_t ty0 = bounds.min_y >= 0 ? bounds.min_y / kTile : -((-bounds.min_y + kTile - 1) / kTile);
  const int64_t tx0 = bounds.min_x >= 0 ? bounds.min_x / kTile : -((-bounds.min_x + kTile - 1) / kTile);
  for (int64_t ty = ty0; ty * kTile < bounds.max_y; ++ty)
    for (int64_t tx = tx0; tx * kTile < bounds.max_x; ++tx) {
      const int64_t x0 = std::max(tx * kTile, bounds.min_x), x1 = std::min((tx + 1) * kTile, bounds.max_x);
      const int64_t y0 = std::max(ty * kTile, bounds.min_y), y1 = std::min((ty + 1) * kTile, bounds.max_y);
      const BlockClassification c =
          fp.classify((x0 + 0.5) * cell_m, (y0 + 0.5) * cell_m, (x1 - 0.5) * cell_m, (y1 - 0.5) * cell_m);
      if (c.kind == BlockKind::kZero) continue;
      const ChunkKey key = WorldGrid::ChunkOf(x0, y0);
      WorldGrid::Chunk* chunk = nullptr;
      for (int64_t y = y0; y < y1; ++y)
        for (int64_t x = x0; x < x1; ++x) {
          const float u = fp.valueAt((x + 0.5) * cell_m, (y + 0.5) * cell_m);
          if (u == 0.0f) continue;
          if (chunk == nullptr) chunk = &dense.chunk(key);
          const int64_t lx = x - int64_t{key.cx} * WorldGrid::kChunkCells;
          const int64_t ly = y - int64_t{key.cy} * WorldGrid::kChunkCells;
          float& v = (*chunk)[static_cast<size_t>(ly * WorldGrid::kChunkCells + lx)];
          const float old = std::isnan(v) ? 0.0f : v;
          v = std::clamp(old + u, -kClampLogOdds, kClampLogOdds);
          bbox.add(x, y);
          if (out != nullptr)
            (*out)[static_cast<size_t>((y - bounds.min_y) * w + (x - bounds.min_x))] = method == Method::kPatch ? v - old : u;
        }
    }
}

// Max |map - dense| over the box (unknown dense cells count as 0), and the cells whose
// observed flag disagrees with "dense is not NaN".
double CompareWithDense(const WaveletMap& map, const WorldGrid& dense, const CellBounds& b, int64_t& observed_mismatch,
                        int64_t& observed_dense) {
  const int64_t width = b.max_x - b.min_x, strip = 64;
  double max_abs_diff = 0.0;
  observed_mismatch = observed_dense = 0;
  std::vector<float> values(static_cast<size_t>(width * strip)), fraction(values.size());
  for (int64_t y0 = b.min_y; y0 < b.max_y; y0 += strip) {
    const int64_t y1 = std::min(y0 + strip, b.max_y);
    if (auto s = map.readLevel(0, {b.min_x, y0, b.max_x, y1}, values.data(), fraction.data()); !s)
      throw CLI::RuntimeError("tessera bench wavelet: " + s.error().ToString(), 2);
    for (int64_t y = y0; y < y1; ++y)
      for (int64_t x = b.min_x; x < b.max_x; ++x) {
        const size_t i = static_cast<size_t>((y - y0) * width + (x - b.min_x));
        const float d = dense.get(x, y);
        const bool known = !std::isnan(d);
        observed_dense += known ? 1 : 0;
        max_abs_diff = std::max(max_abs_diff, std::abs(static_cast<double>(values[i]) - (known ? d : 0.0f)));
        if (known != (fraction[i] == 1.0f)) ++observed_mismatch;
      }
  }
  return max_abs_diff;
}

void RunBenchWavelet(const BenchWaveletCliOptions& o) {
  const Method method = o.method == "lazy" ? Method::kLazy : o.method == "patch" ? Method::kPatch : Method::kFuse;
  const bool lazy = method == Method::kLazy;
  WaveletMapOptions map_options{o.cell_m};
  if (auto s = map_options.validate(); !s) throw CLI::ValidationError("--cell-m", s.error().message);
  auto reader = CarmenLogReader::Open(o.log);
  if (!reader) throw CLI::ValidationError("--log", reader.error().ToString());

  WorldGrid dense(o.cell_m);
  WaveletMap map(map_options);
  Bbox bbox;
  const DiracModelOptions model_options;
  RasterOptions raster;
  raster.algorithm = RasterAlgorithm::kLazy;
  raster.clamp_log_odds = kClampLogOdds;
  std::vector<double> insert_ms, dense_ms;
  std::vector<float> patch;
  int64_t scans = 0, rejected = 0, empty = 0, cells_evaluated = 0, lazy_stops = 0, uniform_updates = 0;
  using Clock = std::chrono::steady_clock;
  const auto t_start = Clock::now();
  while (auto scan = reader->nextScan()) {
    auto model = BuildDiracModel(scan->scan, model_options);
    if (!model) {
      ++rejected;
      continue;
    }
    const Pose2 T_world_sensor = scan->scan.T_world_vehicle * scan->scan.T_vehicle_sensor;
    auto fp = PolarFootprint::Create(*model, T_world_sensor);
    if (!fp) {
      ++rejected;
      continue;
    }
    const CellBounds bounds = fp->cellBounds(o.cell_m);
    ++scans;
    if (bounds.empty()) {
      ++empty;
      continue;
    }
    const auto t0 = Clock::now();
    FuseDense(*fp, bounds, o.cell_m, dense, bbox, method, patch);
    const auto t1 = Clock::now();
    Status s = OkStatus();
    RasterStats st;
    if (method == Method::kLazy) s = map.rasterize(*model, T_world_sensor, raster, &st);
    else if (method == Method::kPatch) s = map.addPatch(bounds, patch.data());
    else s = map.fusePatch(bounds, patch.data(), kClampLogOdds);
    const auto t2 = Clock::now();
    if (!s) throw CLI::RuntimeError("tessera bench wavelet: " + s.error().ToString(), 2);
    dense_ms.push_back(MsBetween(t0, t1));
    insert_ms.push_back(MsBetween(t1, t2));
    cells_evaluated += st.cells_evaluated;
    lazy_stops += st.lazy_stops;
    uniform_updates += st.uniform_updates;
  }
  if (reader->readError()) throw CLI::RuntimeError("tessera bench wavelet: " + reader->readError()->ToString(), 2);
  if (bbox.empty()) throw CLI::ValidationError("--log", "no scan of " + o.log + " observed anything");
  const double replay_s = MsBetween(t_start, Clock::now()) * 1e-3;

  const size_t bytes_before_compact = map.bytesUsed();
  map.compact();
  const CellBounds& b = bbox.b;
  const int64_t width = b.max_x - b.min_x, height = b.max_y - b.min_y;
  const int64_t cells_dense = width * height;
  const int64_t bytes_dense = cells_dense * static_cast<int64_t>(sizeof(float));
  const int64_t bytes_wavelet = static_cast<int64_t>(map.bytesUsed());

  // Equality with the dense reference, strip by strip through readLevel(0).
  int64_t observed_mismatch = 0, observed_dense = 0;
  const double max_abs_diff = CompareWithDense(map, dense, b, observed_mismatch, observed_dense);

  // What the map holds: the share of observed cells at the clamp, and the number of
  // blocks of each level whose cells are not all equal or not all equally observed
  // (the finest such blocks are a floor on the nodes any lossless quadtree needs).
  int64_t at_min = 0, at_max = 0;
  std::vector<int64_t> nonuniform(6, 0);
  {
    const int64_t chunk = WorldGrid::kChunkCells;
    // Per aligned chunk-sized window (64 = 2^6), reading the dense grid (NaN = unknown).
    const int64_t cx0 = b.min_x >= 0 ? b.min_x / chunk : -((-b.min_x + chunk - 1) / chunk);
    const int64_t cy0 = b.min_y >= 0 ? b.min_y / chunk : -((-b.min_y + chunk - 1) / chunk);
    for (int64_t cy = cy0; cy * chunk < b.max_y; ++cy)
      for (int64_t cx = cx0; cx * chunk < b.max_x; ++cx) {
        const WorldGrid::Chunk* c = dense.findChunk({static_cast<int32_t>(cx), static_cast<int32_t>(cy)});
        if (c == nullptr) continue;
        for (float v : *c) {
          if (v <= -kClampLogOdds) ++at_min;
          if (v >= kClampLogOdds) ++at_max;
        }
        for (int level = 1; level <= 6; ++level) {
          const int64_t n = int64_t{1} << level;
          for (int64_t by = 0; by < chunk; by += n)
            for (int64_t bx = 0; bx < chunk; bx += n) {
              const float first = (*c)[static_cast<size_t>(by * chunk + bx)];
              bool same = true;
              for (int64_t y = by; y < by + n && same; ++y)
                for (int64_t x = bx; x < bx + n && same; ++x) {
                  const float v = (*c)[static_cast<size_t>(y * chunk + x)];
                  same = (std::isnan(v) && std::isnan(first)) || v == first;
                }
              if (!same) ++nonuniform[static_cast<size_t>(level - 1)];
            }
        }
      }
  }

  // Point queries.
  std::vector<double> query_ns;
  {
    std::mt19937_64 rng(20240601);
    std::uniform_int_distribution<int64_t> qx(b.min_x, b.max_x - 1), qy(b.min_y, b.max_y - 1);
    constexpr int kBatch = 1000, kBatches = 200;
    std::vector<std::pair<int64_t, int64_t>> cells(kBatch);
    volatile float sink = 0.0f;
    for (int k = 0; k < kBatches; ++k) {
      for (auto& c : cells) c = {qx(rng), qy(rng)};
      const auto t0 = Clock::now();
      float acc = 0.0f;
      for (const auto& [x, y] : cells) acc += map.cell(x, y);
      const auto t1 = Clock::now();
      sink = sink + acc;
      query_ns.push_back(MsBetween(t0, t1) * 1e6 / kBatch);
    }
  }

  const double saved = 1.0 - static_cast<double>(bytes_wavelet) / static_cast<double>(bytes_dense);
  nlohmann::json j;
  j["cells_dense"] = cells_dense;
  j["bytes_dense"] = bytes_dense;
  j["bytes_wavelet"] = bytes_wavelet;
  j["saved_fraction"] = saved;
  j["insert_ms_median"] = Median(insert_ms);
  j["query_ns_median"] = Median(query_ns);
  j["max_abs_diff"] = max_abs_diff;
  j["log"] = o.log;
  j["cell_m"] = o.cell_m;
  j["method"] = lazy ? "lazy (WaveletMap::rasterize, Algorithm 2, clamp 7)"
                     : method == Method::kPatch ? "patch (addPatch of clamped_new - old)"
                                                : "fuse (fusePatch of the update, clamp 7)";
  j["scans"] = scans;
  j["scans_rejected"] = rejected;
  j["scans_without_update"] = empty;
  j["bbox_cells"] = {{"min_x", b.min_x}, {"min_y", b.min_y}, {"width", width}, {"height", height}};
  j["observed_cells"] = observed_dense;
  j["observed_fraction_of_bbox"] = static_cast<double>(observed_dense) / static_cast<double>(cells_dense);
  j["observed_mismatch"] = observed_mismatch;
  j["observed_at_clamp_min"] = at_min;
  j["observed_at_clamp_max"] = at_max;
  j["nonuniform_blocks_level_1_to_6"] = nonuniform;
  j["nodes"] = map.nodeCount();
  j["nodes_by_level"] = map.nodeCountsByLevel();
  j["root_level"] = map.rootLevel();
  j["bytes_wavelet_before_compact"] = bytes_before_compact;
  j["bytes_dense_worldgrid_chunks"] =
      static_cast<int64_t>(dense.chunkCount()) * WorldGrid::kChunkCells * WorldGrid::kChunkCells * 4;
  j["dense_insert_ms_median"] = Median(dense_ms);
  j["replay_s"] = replay_s;
  if (lazy) {
    j["raster_cells_evaluated"] = cells_evaluated;
    j["raster_lazy_stops"] = lazy_stops;
    j["raster_uniform_updates"] = uniform_updates;
  }
  if (!o.compress.empty()) {
    const std::vector<uint8_t> bytes = map.serialize();
    j["compressed"] = nlohmann::json::array();
    for (float t : o.compress) {
      auto copy = WaveletMap::Deserialize(bytes);
      if (!copy) throw CLI::RuntimeError("tessera bench wavelet: " + copy.error().ToString(), 2);
      auto st = copy->compress(t);
      if (!st) throw CLI::ValidationError("--compress", st.error().message);
      copy->compact();
      int64_t mismatch = 0, known = 0;
      const double diff = CompareWithDense(*copy, dense, b, mismatch, known);
      const auto cb = static_cast<int64_t>(copy->bytesUsed());
      j["compressed"].push_back({{"threshold", t},
                                 {"bytes_wavelet", cb},
                                 {"saved_fraction", 1.0 - static_cast<double>(cb) / static_cast<double>(bytes_dense)},
                                 {"nodes", copy->nodeCount()},
                                 {"max_abs_diff", diff},
                                 {"max_error_bound", st->max_error_bound},
                                 {"observed_mismatch", mismatch}});
      std::printf("compress(%g): %lld B, saved %.2f%%, max |diff| %.3g (bound %.3g)\n", t, static_cast<long long>(cb),
                  100.0 * (1.0 - static_cast<double>(cb) / static_cast<double>(bytes_dense)), diff,
                  st->max_error_bound);
    }
  }
  j["machine"] = MachineDescription();

  std::printf("%s: %lld scans, bbox %lld x %lld cells of %g m, %lld observed\n", o.log.c_str(),
              static_cast<long long>(scans), static_cast<long long>(width), static_cast<long long>(height), o.cell_m,
              static_cast<long long>(observed_dense));
  std::printf("dense %lld B, wavelet %lld B (%zu nodes): saved %.2f%%; insert median %.3f ms (%s), query median "
              "%.1f ns, max |diff| %.3g, observed mismatch %lld\n",
              static_cast<long long>(bytes_dense), static_cast<long long>(bytes_wavelet), map.nodeCount(),
              100.0 * saved, Median(insert_ms), o.method.c_str(), Median(query_ns), max_abs_diff,
              static_cast<long long>(observed_mismatch));
  std::ofstream out(o.json);
  out << j.dump(2) << "\n";
  out.close();
  if (!out) throw CLI::RuntimeError("tessera bench wavelet: cannot write " + o.json, 2);
}

}  // namespace

void AddBenchWaveletCommand(CLI::App& bench) {
  auto o = std::make_shared<BenchWaveletCliOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "wavelet", "Memory of the wavelet world map against a dense grid over a whole log (paper 001); docs/wavelet.md");
  cmd->add_option("--log", o->log, "CARMEN log (.log or .log.gz)")->required();
  cmd->add_option("--cell-m", o->cell_m, "cell size in metres")->capture_default_str();
  cmd->add_option("--json", o->json, "output JSON file")->required();
  cmd->add_option("--method", o->method,
                  "how scans enter the wavelet map: lazy (hierarchical rasterization, Algorithm 2), patch "
                  "(addPatch of clamped_new - old from the dense reference) or fuse (fusePatch of the update)")
      ->check(CLI::IsMember({"lazy", "patch", "fuse"}))
      ->capture_default_str();
  cmd->add_option("--compress", o->compress,
                  "also report lossy compress(T) of the final map for these thresholds (log-odds), comma-separated")
      ->delimiter(',');
  cmd->callback([o] { RunBenchWavelet(*o); });
}

}  // namespace tessera
