#include "bench/WaveletBenchmark.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <random>

#include "bench/SampleStatistics.h"
#include "bench/WaveletLiveReplay.h"
#include "components/CarmenLogReader.h"
#include "components/DiracModel.h"
#include "core/IntegerDivision.h"
#include "wavelet/WaveletMap.h"

namespace tessera {

namespace {

constexpr float kWaveletClampLogOdds = 7.0f;
// Paper 001's piecewise-constant log-odds (eq. 8, its experiments' values, footnote 5).
constexpr float kPaperEmptyLogOdds = -5.46f, kPaperOccupiedLogOdds = 16.97f;
constexpr int64_t kTile = 16;  // divides WorldGrid::kChunkCells
// kLive: a cell further than this from fusion's last published value is counted off it
// (far above the tree's rounding, far below one scan's evidence).
constexpr float kOffPublishedLogOdds = 1e-3f;
using Clock = std::chrono::steady_clock;

double WaveletMsBetween(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

Error InvalidWaveletOption(const std::string& message) { return MakeError(ErrorKind::kInvalidArgument, message); }

// Running bounding box of observed cells.
struct Bbox {
  CellBounds b{INT64_MAX, INT64_MAX, INT64_MIN, INT64_MIN};
  void add(int64_t x, int64_t y) {
    b.min_x = std::min(b.min_x, x), b.min_y = std::min(b.min_y, y);
    b.max_x = std::max(b.max_x, x + 1), b.max_y = std::max(b.max_y, y + 1);
  }
  bool empty() const { return b.max_x <= b.min_x; }
};

// Fuses one scan into the dense reference, new = clamp(old + u, +-clamp) (an infinite
// clamp: the linear sum); for kPatch also writes (clamped_new - old), for kFuse the
// update u, for every cell of `bounds` into `patch` (row-major).
void FuseDense(const PolarFootprint& fp, const CellBounds& bounds, double cell_m, float clamp, WorldGrid& dense,
               Bbox& bbox, WaveletInsertMethod method, std::vector<float>& patch) {
  const bool patched = method == WaveletInsertMethod::kPatch || method == WaveletInsertMethod::kFuse;
  std::vector<float>* out = patched ? &patch : nullptr;
  const int64_t w = bounds.max_x - bounds.min_x;
  if (out != nullptr) out->assign(static_cast<size_t>(w * (bounds.max_y - bounds.min_y)), 0.0f);
  // Tiles aligned to the world (and so to the dense chunks).
  const int64_t ty0 = FloorDiv(bounds.min_y, kTile), tx0 = FloorDiv(bounds.min_x, kTile);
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
          v = std::clamp(old + u, -clamp, clamp);
          bbox.add(x, y);
          if (out != nullptr)
            (*out)[static_cast<size_t>((y - bounds.min_y) * w + (x - bounds.min_x))] =
                method == WaveletInsertMethod::kPatch ? v - old : u;
        }
    }
}

// Max |map - dense| over the box (unknown dense cells count as 0), and the cells whose
// observed flag disagrees with "dense is not NaN".
Expected<double> CompareWithDense(const WaveletMap& map, const WorldGrid& dense, const CellBounds& b,
                                  int64_t& observed_mismatch, int64_t& observed_dense) {
  const int64_t width = b.max_x - b.min_x, strip = 64;
  double max_abs_diff = 0.0;
  observed_mismatch = observed_dense = 0;
  std::vector<float> values(static_cast<size_t>(width * strip)), fraction(values.size());
  for (int64_t y0 = b.min_y; y0 < b.max_y; y0 += strip) {
    const int64_t y1 = std::min(y0 + strip, b.max_y);
    if (auto s = map.readLevel(0, {b.min_x, y0, b.max_x, y1}, values.data(), fraction.data()); !s) return s.error();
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

// What the map holds: the observed cells at the clamp, and the number of blocks of each
// level whose cells are not all equal or not all equally observed (the finest such
// blocks are a floor on the nodes any lossless quadtree needs).
void CountDenseStructure(const WorldGrid& dense, const CellBounds& b, WaveletBenchmarkResult& r) {
  r.nonuniform_blocks_level_1_to_6.assign(6, 0);
  const int64_t chunk = WorldGrid::kChunkCells;
  // Per aligned chunk-sized window (64 = 2^6), reading the dense grid (NaN = unknown).
  for (int64_t cy = FloorDiv(b.min_y, chunk); cy * chunk < b.max_y; ++cy)
    for (int64_t cx = FloorDiv(b.min_x, chunk); cx * chunk < b.max_x; ++cx) {
      const WorldGrid::Chunk* c = dense.findChunk({static_cast<int32_t>(cx), static_cast<int32_t>(cy)});
      if (c == nullptr) continue;
      for (float v : *c) {
        if (v <= -kWaveletClampLogOdds) ++r.observed_at_clamp_min;
        if (v >= kWaveletClampLogOdds) ++r.observed_at_clamp_max;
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
            if (!same) ++r.nonuniform_blocks_level_1_to_6[static_cast<size_t>(level - 1)];
          }
      }
    }
}

// Median time of a point query, ns, over batches of random cells of the box.
double QueryNsMedian(const WaveletMap& map, const CellBounds& b) {
  std::vector<double> query_ns;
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
    query_ns.push_back(WaveletMsBetween(t0, t1) * 1e6 / kBatch);
  }
  return Median(query_ns);
}

Status AddCompressedRows(const WaveletMap& map, const WorldGrid& dense, const std::vector<float>& thresholds,
                         WaveletBenchmarkResult& r) {
  const std::vector<uint8_t> bytes = map.serialize();
  for (float t : thresholds) {
    auto copy = WaveletMap::Deserialize(bytes);
    if (!copy) return MakeError(ErrorKind::kEnvironment, copy.error().ToString());
    auto st = copy->compress(t);
    if (!st) return InvalidWaveletOption("--compress: " + st.error().message);
    copy->compact();
    WaveletCompressedRow row;
    int64_t known = 0;
    auto diff = CompareWithDense(*copy, dense, r.bbox, row.observed_mismatch, known);
    if (!diff) return MakeError(ErrorKind::kEnvironment, diff.error().ToString());
    row.threshold = t;
    row.bytes_wavelet = static_cast<int64_t>(copy->bytesUsed());
    row.saved_fraction = 1.0 - static_cast<double>(row.bytes_wavelet) / static_cast<double>(r.bytes_dense);
    row.nodes = copy->nodeCount();
    row.max_abs_diff = *diff;
    row.max_error_bound = st->max_error_bound;
    r.compressed.push_back(row);
  }
  return OkStatus();
}

// kLive: the end of the log for fusion and the gateway; the gateway's tree into `map`
// (through its file, compacted) and the per-publication times into the medians' inputs.
Status FinishLive(WaveletLiveReplay& live, WaveletMap& map, std::vector<double>& insert_ms,
                  std::vector<double>& dense_ms, WaveletBenchmarkResult& r) {
  if (auto s = live.finish(); !s) return MakeError(ErrorKind::kEnvironment, s.error().ToString());
  const WorldMap& world = live.worldMap();
  r.bytes_wavelet_before_compact = static_cast<int64_t>(world.bytesUsed());
  auto copy = WaveletMap::Deserialize(world.snapshot().wavelet);
  if (!copy) return MakeError(ErrorKind::kEnvironment, copy.error().ToString());
  map = std::move(*copy);
  map.compact();
  r.live_bytes_wavelet_compacted = static_cast<int64_t>(map.bytesUsed());
  r.live_scans_fused = static_cast<int64_t>(live.scansFused());
  r.live_scans_rejected = static_cast<int64_t>(live.scansRejected());
  r.live_chunks_evicted = static_cast<int64_t>(live.chunksEvicted());
  r.live_chunks_published = static_cast<int64_t>(live.publishedGrid().chunkCount());
  r.live_publications = static_cast<int64_t>(live.publications().size());
  double apply_ms = 0.0;
  for (const WaveletLivePublication& p : live.publications()) {
    apply_ms += p.apply_ms;
    if (p.scans == 0) continue;  // finish() published with no scan of its own
    insert_ms.push_back(p.apply_ms / static_cast<double>(p.scans));
    dense_ms.push_back(p.fuse_ms / static_cast<double>(p.scans));
  }
  r.live_apply_ms_per_scan_mean = apply_ms / static_cast<double>(std::max<int64_t>(1, r.live_scans_fused));
  const nlohmann::json status = world.status()["map"];
  r.live_compactions = status["compactions"].get<uint64_t>();
  r.live_compaction_ms_total = status["compaction_ms_total"].get<double>();
  r.live_compaction_ms_last = status["compaction_ms_last"].get<double>();
  return OkStatus();
}

// kLive: the gateway's tree (`map`) against what fusion published last of every
// chunk, over both maps' extents; the same values in a tree built in one pass (no
// history of small deltas) and the non-uniform blocks of fusion's grid, i.e. what the
// live map's structure needs.
Status CompareLive(const WaveletLiveReplay& live, const WaveletMap& map, const WaveletMapOptions& map_options,
                   WaveletBenchmarkResult& r) {
  const WorldGrid& published = live.publishedGrid();
  const CellBounds b = Union(Union(r.bbox, live.worldMap().bounds()), published.bounds());
  int64_t known = 0;
  auto d = CompareWithDense(map, published, b, r.live_observed_mismatch_vs_published, known);
  if (!d) return MakeError(ErrorKind::kEnvironment, d.error().ToString());
  r.live_max_abs_diff_vs_published = *d;
  WaveletMap rebuilt(map_options);
  Status st = OkStatus();
  std::vector<float> values, held(static_cast<size_t>(WorldGrid::kChunkCells * WorldGrid::kChunkCells));
  published.forEachChunk([&](ChunkKey key, const WorldGrid::Chunk& c) {
    const int64_t n = WorldGrid::kChunkCells;
    const CellBounds cells{key.cx * n, key.cy * n, key.cx * n + n, key.cy * n + n};
    if (st) st = map.readLevel(0, cells, held.data());
    const bool evicted = live.everEvicted(key);
    for (size_t i = 0; st && i < c.size(); ++i)
      if (!std::isnan(c[i]) && std::abs(held[i] - c[i]) > kOffPublishedLogOdds) {
        ++r.live_cells_off_published;
        if (!evicted) ++r.live_cells_off_published_never_evicted;
      }
    values.resize(c.size());
    for (size_t i = 0; i < c.size(); ++i) values[i] = std::isnan(c[i]) ? 0.0f : c[i];
    if (st) st = rebuilt.fusePatch(cells, values.data(), kWaveletClampLogOdds);
  });
  if (!st) return MakeError(ErrorKind::kEnvironment, st.error().ToString());
  rebuilt.compact();
  r.live_bytes_wavelet_rebuilt = static_cast<int64_t>(rebuilt.bytesUsed());
  r.live_nodes_rebuilt = rebuilt.nodeCount();
  WaveletBenchmarkResult structure;
  CountDenseStructure(published, published.bounds(), structure);
  r.live_published_nonuniform_blocks_level_1_to_6 = structure.nonuniform_blocks_level_1_to_6;
  return OkStatus();
}

// kPaperConstant: the Dirac model's beams with the same extents (the hit is the last
// written cell), their values replaced by the paper's two constants.
void ToPaperConstant(PolarModel& model) {
  for (int b = 0; b < model.beams().beam_count; ++b) {
    const int e = model.extent(b);
    if (e == 0) continue;
    float* v = model.beam(b);
    std::fill(v, v + e - 1, kPaperEmptyLogOdds);
    v[e - 1] = kPaperOccupiedLogOdds;
    model.setWrittenExtent(b, e);
  }
}

// compare_algorithms: the other algorithm's map and its own dense reference.
struct OtherAlgorithm {
  RasterOptions raster;
  float dense_clamp = kWaveletClampLogOdds;
  WaveletMap map;
  WorldGrid dense;
  std::vector<double> ms;
  int64_t cells_evaluated = 0;
};

RasterOptions RasterFor(RasterAlgorithm algorithm) {
  RasterOptions raster;
  raster.algorithm = algorithm;
  raster.clamp_log_odds = kWaveletClampLogOdds;  // read by kLazy only
  return raster;
}

}  // namespace

Expected<WaveletBenchmarkResult> RunWaveletBenchmark(const WaveletBenchmarkOptions& o) {
  const WaveletInsertMethod method = o.method;
  WaveletMapOptions map_options{o.cell_m};
  if (auto s = map_options.validate(); !s) return InvalidWaveletOption("--cell-m: " + s.error().message);
  const bool rasterized = method == WaveletInsertMethod::kLazy || method == WaveletInsertMethod::kExhaustive;
  if (o.compare_algorithms && !rasterized)
    return InvalidWaveletOption("--compare-algorithms: needs --method lazy or exhaustive (it times both rasterizations)");
  if (o.model != WaveletScanModel::kDirac && method == WaveletInsertMethod::kLive)
    return InvalidWaveletOption("--model: --method live builds its scans with the laser process's own model");
  auto reader = CarmenLogReader::Open(o.log_path);
  if (!reader) return InvalidWaveletOption("--log: " + reader.error().ToString());

  WaveletBenchmarkResult r;
  WorldGrid dense(o.cell_m);
  WaveletMap map(map_options);
  Bbox bbox;
  const DiracModelOptions model_options;
  const bool linear = method == WaveletInsertMethod::kExhaustive;
  const RasterOptions raster = RasterFor(linear ? RasterAlgorithm::kExhaustive : RasterAlgorithm::kLazy);
  const float dense_clamp = linear ? std::numeric_limits<float>::infinity() : kWaveletClampLogOdds;
  std::unique_ptr<OtherAlgorithm> other;
  if (o.compare_algorithms)
    other.reset(new OtherAlgorithm{RasterFor(linear ? RasterAlgorithm::kLazy : RasterAlgorithm::kExhaustive),
                                   linear ? kWaveletClampLogOdds : std::numeric_limits<float>::infinity(),
                                   WaveletMap(map_options), WorldGrid(o.cell_m), {}, 0});
  std::vector<double> insert_ms, dense_ms;
  std::vector<float> patch;
  std::unique_ptr<WaveletLiveReplay> live;
  if (method == WaveletInsertMethod::kLive) {
    WaveletLiveOptions lo;
    lo.cell_m = o.cell_m;
    lo.replay_hz = o.live_replay_hz;
    if (auto s = lo.validate(); !s) return InvalidWaveletOption("--replay-hz: " + s.error().message);
    auto made = WaveletLiveReplay::Create(lo);
    if (!made) return MakeError(ErrorKind::kEnvironment, made.error().ToString());
    live = std::move(*made);
  }
  const auto t_start = Clock::now();
  while (auto scan = reader->nextScan()) {
    // The live path takes every scan the log gives; it models and rejects them itself.
    if (live)
      if (auto s = live->addScan(scan->scan); !s) return MakeError(ErrorKind::kEnvironment, s.error().ToString());
    auto model = BuildDiracModel(scan->scan, model_options);
    if (!model) {
      ++r.scans_rejected;
      continue;
    }
    if (o.model == WaveletScanModel::kPaperConstant) ToPaperConstant(*model);
    const Pose2 T_world_sensor = scan->scan.T_world_vehicle * scan->scan.T_vehicle_sensor;
    auto fp = PolarFootprint::Create(*model, T_world_sensor);
    if (!fp) {
      ++r.scans_rejected;
      continue;
    }
    const CellBounds bounds = fp->cellBounds(o.cell_m);
    ++r.scans;
    if (bounds.empty()) {
      ++r.scans_without_update;
      continue;
    }
    if (other) {
      Bbox same;  // the observed cells are those of the main reference
      FuseDense(*fp, bounds, o.cell_m, other->dense_clamp, other->dense, same, method, patch);
    }
    // The other algorithm, first on odd scans and after the main one on even scans.
    auto rasterize_other = [&]() -> Status {
      RasterStats ost;
      const auto a = Clock::now();
      Status os = other->map.rasterize(*model, T_world_sensor, other->raster, &ost);
      other->ms.push_back(WaveletMsBetween(a, Clock::now()));
      other->cells_evaluated += ost.cells_evaluated;
      return os;
    };
    const bool other_first = other && r.scans % 2 == 1;
    if (other_first)
      if (auto os = rasterize_other(); !os) return MakeError(ErrorKind::kEnvironment, os.error().ToString());
    const auto t0 = Clock::now();
    FuseDense(*fp, bounds, o.cell_m, dense_clamp, dense, bbox, method, patch);
    const auto t1 = Clock::now();
    Status s = OkStatus();
    RasterStats st;
    if (method == WaveletInsertMethod::kLive) s = OkStatus();  // timed per publication
    else if (rasterized) s = map.rasterize(*model, T_world_sensor, raster, &st);
    else if (method == WaveletInsertMethod::kPatch) s = map.addPatch(bounds, patch.data());
    else s = map.fusePatch(bounds, patch.data(), kWaveletClampLogOdds);
    const auto t2 = Clock::now();
    if (!s) return MakeError(ErrorKind::kEnvironment, s.error().ToString());
    if (other && !other_first)
      if (auto os = rasterize_other(); !os) return MakeError(ErrorKind::kEnvironment, os.error().ToString());
    if (!live) {
      dense_ms.push_back(WaveletMsBetween(t0, t1));
      insert_ms.push_back(WaveletMsBetween(t1, t2));
    }
    r.raster_cells_evaluated += st.cells_evaluated;
    r.raster_lazy_stops += st.lazy_stops;
    r.raster_uniform_updates += st.uniform_updates;
  }
  if (reader->readError()) return MakeError(ErrorKind::kEnvironment, reader->readError()->ToString());
  if (bbox.empty()) return InvalidWaveletOption("--log: no scan of " + o.log_path + " observed anything");
  r.replay_s = WaveletMsBetween(t_start, Clock::now()) * 1e-3;

  if (live) {
    if (auto s = FinishLive(*live, map, insert_ms, dense_ms, r); !s) return s.error();
  } else {
    r.bytes_wavelet_before_compact = static_cast<int64_t>(map.bytesUsed());
    map.compact();
  }
  r.bbox = bbox.b;
  r.cells_dense = (r.bbox.max_x - r.bbox.min_x) * (r.bbox.max_y - r.bbox.min_y);
  r.bytes_dense = r.cells_dense * static_cast<int64_t>(sizeof(float));
  r.bytes_wavelet = live ? r.bytes_wavelet_before_compact : static_cast<int64_t>(map.bytesUsed());
  r.saved_fraction = 1.0 - static_cast<double>(r.bytes_wavelet) / static_cast<double>(r.bytes_dense);

  // Equality with the dense reference, strip by strip through readLevel(0).
  auto diff = CompareWithDense(map, dense, r.bbox, r.observed_mismatch, r.observed_cells);
  if (!diff) return MakeError(ErrorKind::kEnvironment, diff.error().ToString());
  r.max_abs_diff = *diff;
  if (other) {
    int64_t mismatch = 0, known = 0;
    auto other_diff = CompareWithDense(other->map, other->dense, r.bbox, mismatch, known);
    if (!other_diff) return MakeError(ErrorKind::kEnvironment, other_diff.error().ToString());
    const double main_ms = Median(insert_ms), other_ms = Median(other->ms);
    r.algorithm1_ms_median = linear ? main_ms : other_ms;
    r.algorithm2_ms_median = linear ? other_ms : main_ms;
    r.algorithm2_speedup = r.algorithm1_ms_median / r.algorithm2_ms_median;
    r.algorithm1_max_abs_diff = linear ? r.max_abs_diff : *other_diff;
    r.algorithm2_max_abs_diff = linear ? *other_diff : r.max_abs_diff;
    r.algorithm1_cells_evaluated = linear ? r.raster_cells_evaluated : other->cells_evaluated;
    r.algorithm2_cells_evaluated = linear ? other->cells_evaluated : r.raster_cells_evaluated;
    other.reset();  // its maps are not needed below
  }
  if (live)
    if (auto s = CompareLive(*live, map, map_options, r); !s) return s.error();
  CountDenseStructure(dense, r.bbox, r);
  r.query_ns_median = QueryNsMedian(map, r.bbox);
  r.insert_ms_median = Median(insert_ms);
  r.dense_insert_ms_median = Median(dense_ms);
  r.nodes = live ? live->worldMap().nodeCount() : map.nodeCount();
  r.nodes_by_level = map.nodeCountsByLevel();
  r.root_level = map.rootLevel();
  r.bytes_dense_worldgrid_chunks =
      static_cast<int64_t>(dense.chunkCount()) * WorldGrid::kChunkCells * WorldGrid::kChunkCells * 4;
  if (!o.compress_thresholds.empty())
    if (auto s = AddCompressedRows(map, dense, o.compress_thresholds, r); !s) return s.error();
  return r;
}

}  // namespace tessera
