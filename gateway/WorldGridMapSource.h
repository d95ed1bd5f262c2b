#pragma once
// A MapSource over a core/WorldGrid (pure, thread-safe): for tests that have a
// dense-chunked grid rather than the wavelet world map (the gateway, and its load
// benchmark gateway/bench/TileServerBench.cc, serve gateway/WorldMap.h).
//
// readLevel(l, blocks) is the mean log-odds of the observed cells of each 2^l x 2^l
// block (NaN when none), as MapSource.h defines. bounds() is the bounding box of the
// cells ever observed (it never shrinks: a setChunk that clears cells leaves it as
// it was, which only makes the pyramid a little larger than needed).
//
// Reads cost what they return, not the area: each chunk keeps the sums and counts
// of its observed cells at levels 1..6 (a mean pyramid up to the 64-cell chunk,
// recomputed for the chunks a mutation touches), so a coarse tile visits a few
// entries per chunk instead of every cell.
//
// Every mutation (add, setChunk, apply) is one version: version() grows by one and
// the cell rectangle it touched is appended to a change log of at most
// change_log_entries entries; changesSince(v) for a v older than the oldest kept
// entry answers `everything`.
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <shared_mutex>
#include <unordered_map>

#include "gateway/MapSource.h"

namespace tessera {

struct WorldGridMapSourceOptions {
  size_t change_log_entries = 4096;  // >= 1
  Status validate() const;
};

class WorldGridMapSource : public MapSource {
 public:
  // TESSERA_CHECKs cell_m > 0 and valid options (programming errors in a test tool).
  explicit WorldGridMapSource(double cell_m, WorldGridMapSourceOptions options = {});

  // WorldGrid::add under the write lock; one version, region = that cell.
  void add(int64_t ix, int64_t iy, float delta, float clamp);
  // WorldGrid::setChunk; one version, region = the chunk's cells.
  void setChunk(ChunkKey key, const float* values);
  // Runs `mutate` on the grid under the write lock; one version, region = `changed`
  // (the caller promises `mutate` touched no cell outside it; bounds() grows by the
  // observed cells inside it).
  void apply(const CellBounds& changed, const std::function<void(WorldGrid&)>& mutate);
  // The object status() returns (default: {}).
  void setStatus(nlohmann::json status);
  // Reads the grid under the read lock.
  void read(const std::function<void(const WorldGrid&)>& f) const;

  double cellSize() const override { return cell_m_; }
  CellBounds bounds() const override;
  using MapSource::readLevel;
  Status readLevel(int level, const CellBounds& blocks, BlockReduction reduction, float* out) const override;
  uint64_t version() const override;
  MapChanges changesSince(uint64_t version) const override;
  nlohmann::json status() const override;

 private:
  void recordLocked(const CellBounds& changed);  // version + log + bounds
  void growBoundsLocked(int64_t ix, int64_t iy);
  void summarizeLocked(ChunkKey key);  // recomputes the chunk's pyramid (and bounds)
  void summarizeLocked(const CellBounds& cells);

  static constexpr int kSummaryLevels = 6;  // 2^6 = WorldGrid::kChunkCells
  struct ChunkSummary {
    // Level l in 1..6 at [l - 1]: (64 >> l)^2 entries, row-major, row = y.
    std::vector<double> sum[kSummaryLevels];
    std::vector<uint32_t> count[kSummaryLevels];
  };
  std::unordered_map<ChunkKey, ChunkSummary, ChunkKeyHash> summaries_;

  const double cell_m_;
  const WorldGridMapSourceOptions options_;
  mutable std::shared_mutex mu_;
  WorldGrid grid_;
  CellBounds observed_;  // empty until the first observed cell
  uint64_t version_ = 0;
  struct Change {
    uint64_t version;
    CellBounds cells;
  };
  std::deque<Change> log_;
  nlohmann::json status_ = nlohmann::json::object();
};

}  // namespace tessera
