#pragma once
// `bench wavelet`: the memory of the wavelet world map (paper 001, section V) on a whole
// real log, against a dense grid. Figures: docs/wavelet.md.
//
// Definitions:
//   - Scans: every FLASER / ROBOTLASER1 scan of the log, BuildDiracModel with default
//     options (no-return beams discarded: unknown, as the paper does), posed at
//     T_world_vehicle * T_vehicle_sensor.
//   - Dense reference: a WorldGrid at cell_m; each scan adds the model's value at every
//     cell centre (PolarFootprint::valueAt, point sampling), new = clamp(old + u, +-7)
//     where u != 0 (WorldGrid::add). Cells are visited in 16 x 16 tiles of the scan's
//     footprint and a tile PolarFootprint::classify calls kZero is skipped.
//   - cells_dense / bytes_dense: the bounding box of the observed cells (any cell that
//     ever got u != 0), times 4 bytes (one float per cell): the paper's comparison ("an
//     OG of the size of the bounding box of all the range measurements").
//   - Scan model (WaveletScanModel): kDirac is BuildDiracModel's (l_emp depends on the
//     hit cell, so beams rarely share it); kPaperConstant keeps every beam's extent and
//     replaces its values by paper 001's piecewise-constant log-odds (eq. 8, footnote 5:
//     l_emp = -5.46 before the hit, l_occ = 16.97 at it, 0 behind): one l_emp per
//     scan, which is what lets Algorithm 1 update a block inside the field of view as a
//     whole across beams. Both the dense reference and the wavelet map read that model.
//   - Wavelet map: kLazy: WaveletMap::rasterize with Algorithm 2 and the same clamp,
//     straight from the polar model; kExhaustive: rasterize with Algorithm 1, linear,
//     and then the dense reference is the unclamped sum, new = old + u (max_abs_diff and
//     the counts below are against that); kPatch: the dense patch delta path, addPatch of
//     (clamped_new - old) per cell of the scan's footprint, old and new taken from the
//     dense reference; kFuse: fusePatch (clamped in the tree) of the scan's
//     point-sampled update u over the footprint.
//   - bytes_wavelet: WaveletMap::bytesUsed() after compact() (pools with no slack);
//     bytes_wavelet_before_compact is the same before it.
//   - insert_ms_median: median over scans of the wavelet insert alone;
//     dense_insert_ms_median the same for the dense reference.
//   - query_ns_median: WaveletMap::cell on uniformly random cells of the bounding box
//     (fixed seed), timed in batches of 1000, median over batches, per query.
//   - max_abs_diff: max over every cell of the bounding box of |wavelet - dense|, unknown
//     dense cells counting as 0; observed_mismatch counts cells whose observed flag
//     differs from "dense cell is not NaN".
//   - kLive (bench/WaveletLiveReplay.h): the scans through the laser process's model,
//     fusion's service (cpu warp: area-weighted, not point-sampled, and the models
//     quantised on the wire, so it is not the dense reference's map: max_abs_diff
//     measures how far the live map is from it) and the gateway's MapFeed and
//     WorldMap. bytes_wavelet is the gateway's tree at the end as it holds it (it
//     compacts by WorldMapOptions' policy: bytes_wavelet_before_compact is the same);
//     live_bytes_wavelet_compacted the same tree compacted; live_compactions,
//     live_compaction_ms_total and live_compaction_ms_last (the latest, on the largest
//     tree) are the gateway's own compactions (its status's map block). nodes: the gateway's tree. insert_ms_median: median
//     over fusion's publications of the gateway's decode and apply of it per scan fused
//     since the one before; dense_insert_ms_median the same of fusion's encode, decode,
//     warp, add and publication. live_max_abs_diff_vs_published: the gateway's map
//     against the last value fusion published of every cell
//     (WaveletLiveReplay::publishedGrid), over both maps' extents: float rounding, but
//     where fusion evicted a chunk and saw it again (then the gateway adds fusion's
//     new evidence onto what it held, in every cell); live_cells_off_published counts
//     the cells more than 1e-3 off, live_cells_off_published_never_evicted those of
//     them in chunks fusion never evicted (float rounding only: 0 expected).
//     live_bytes_wavelet_rebuilt / live_nodes_rebuilt: fusion's published values
//     fused into a fresh tree chunk by chunk, compacted (the same values without the
//     gateway's history of deltas); live_published_nonuniform_blocks_level_1_to_6 as
//     nonuniform_blocks_level_1_to_6, of fusion's published grid.
//     Query times and compress rows read the gateway's tree through its file.
//   - compare_algorithms (kLazy or kExhaustive): every scan is also rasterized with the
//     other algorithm into a second map, from the same model and pose, the two in
//     alternating order (odd scans the other first) so neither always runs on warm
//     caches. algorithm1_ms_median / algorithm2_ms_median: median per-scan
//     rasterize of Algorithm 1 (kExhaustive) / Algorithm 2 (kLazy); algorithm2_speedup
//     their ratio; algorithm1_max_abs_diff against the unclamped dense sum,
//     algorithm2_max_abs_diff against the clamped one; algorithm*_cells_evaluated
//     the finest-level samples each took (RasterStats).
//   - compress thresholds: after the lossless numbers, a copy of the final map (through
//     serialize/Deserialize) per threshold, compress(T), compact(): its bytes, saving,
//     max |diff| against the dense map and compress()'s error bound.
#include <cstdint>
#include <string>
#include <vector>

#include "core/Expected.h"
#include "core/WorldGrid.h"

namespace tessera {

enum class WaveletInsertMethod { kLazy, kExhaustive, kPatch, kFuse, kLive };
enum class WaveletScanModel { kDirac, kPaperConstant };

struct WaveletBenchmarkOptions {
  std::string log_path;
  double cell_m = 0.05;
  WaveletInsertMethod method = WaveletInsertMethod::kLazy;
  std::vector<float> compress_thresholds;  // log-odds
  double live_replay_hz = 0.0;  // kLive: WaveletLiveOptions::replay_hz
  WaveletScanModel model = WaveletScanModel::kDirac;  // not kLive (it has its own)
  bool compare_algorithms = false;                    // kLazy or kExhaustive only
};

struct WaveletCompressedRow {
  float threshold = 0.0f;
  int64_t bytes_wavelet = 0;
  double saved_fraction = 0.0;
  size_t nodes = 0;
  double max_abs_diff = 0.0;
  double max_error_bound = 0.0;
  int64_t observed_mismatch = 0;
};

struct WaveletBenchmarkResult {
  int64_t scans = 0, scans_rejected = 0, scans_without_update = 0;
  CellBounds bbox{};
  int64_t cells_dense = 0, bytes_dense = 0, bytes_wavelet = 0;
  int64_t bytes_wavelet_before_compact = 0, bytes_dense_worldgrid_chunks = 0;
  double saved_fraction = 0.0;
  double insert_ms_median = 0.0, dense_insert_ms_median = 0.0, query_ns_median = 0.0, replay_s = 0.0;
  double max_abs_diff = 0.0;
  int64_t observed_cells = 0, observed_mismatch = 0, observed_at_clamp_min = 0, observed_at_clamp_max = 0;
  std::vector<int64_t> nonuniform_blocks_level_1_to_6;
  size_t nodes = 0;
  std::vector<size_t> nodes_by_level;
  int root_level = 0;
  int64_t raster_cells_evaluated = 0, raster_lazy_stops = 0, raster_uniform_updates = 0;  // kLazy, kExhaustive
  // compare_algorithms only.
  double algorithm1_ms_median = 0.0, algorithm2_ms_median = 0.0, algorithm2_speedup = 0.0;
  double algorithm1_max_abs_diff = 0.0, algorithm2_max_abs_diff = 0.0;
  int64_t algorithm1_cells_evaluated = 0, algorithm2_cells_evaluated = 0;
  // kLive only (bench/WaveletLiveReplay.h).
  int64_t live_bytes_wavelet_compacted = 0, live_scans_fused = 0, live_scans_rejected = 0;
  int64_t live_chunks_evicted = 0, live_chunks_published = 0, live_publications = 0;
  double live_apply_ms_per_scan_mean = 0.0, live_max_abs_diff_vs_published = 0.0;
  int64_t live_observed_mismatch_vs_published = 0, live_cells_off_published = 0;
  int64_t live_cells_off_published_never_evicted = 0;
  uint64_t live_compactions = 0;
  double live_compaction_ms_total = 0.0, live_compaction_ms_last = 0.0;
  int64_t live_bytes_wavelet_rebuilt = 0;
  size_t live_nodes_rebuilt = 0;
  std::vector<int64_t> live_published_nonuniform_blocks_level_1_to_6;
  std::vector<WaveletCompressedRow> compressed;
};

// Errors: kInvalidArgument names the option ("--log: why"); others are the map's or
// the log's own.
Expected<WaveletBenchmarkResult> RunWaveletBenchmark(const WaveletBenchmarkOptions& o);

}  // namespace tessera
