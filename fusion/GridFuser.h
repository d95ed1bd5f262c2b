#pragma once
// The fusion core: validated sensor models in, a clamped world-aligned log-odds
// grid out (docs/models.md §1: fusion across sensors and time is a sum of log-ratios).
// Pure: the DDS service feeds it samples and publishes what it marks dirty.
//
// Dynamic scenes: every cell is clamped to [-clamp_log_odds, +clamp_log_odds]
// (paper 002's +-7), so evidence never piles up beyond what a few scans can undo:
// a cell at +clamp becomes free (L < 0) after floor(clamp/|l_emp|) + 1 scans that see
// through it and reaches -clamp after ceil(2 clamp/|l_emp|) (docs/fusion.md gives
// the numbers for the default Dirac model; tests/fusion/GridFuserTest.cc checks them).
//
// Safety radius (GPU paper §IV): cells whose centre lies within safety_radius_m of
// a sensor take the worst case, the most occupied value of the polar cells they
// overlap, instead of the warp's area-weighted mean, so an obstacle right at the
// sensor is never diluted by the free space around it in a large Cartesian cell.
// Off (0) by default: the paper's radius is lost in its OCR, and near the sensor
// the polar cells are far smaller than a 5 cm cell only within ~ cell / angle step
// (5.7 m for 0.5 degree beams), where the Dirac model is almost all free space.
//
// Memory: the grid holds only chunks something was seen in. evictChunksFarFrom()
// drops published chunks far from the vehicle (the gateway keeps the world map),
// which bounds fusion's memory by the eviction disc (docs/fusion.md).
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <span>
#include <vector>

#include "core/PolarModel.h"
#include "core/WorldGrid.h"
#include "fusion/LatencyHistogram.h"
#include "fusion/ShardPartition.h"
#include "fusion/StageTimes.h"
#include "fusion/WarpBackend.h"

namespace tessera {

// Where the fused grid of the region being observed is kept.
enum class GridResidence {
  // The host's WorldGrid only: each model is warped (on any backend), then added there.
  kHost,
  // The backend's own grid (fusion/ResidentGrid.h: a GPU's), over a square of
  // resident_region_cells around the sensors: models are added and clamped there in
  // batches, and only the chunks a batch changed are read back into the WorldGrid,
  // which stays the map every output reads. A model reaching outside the region moves
  // the region (reloaded from the WorldGrid) or, when it cannot, is warped and added
  // on the host and its cells written back. One lane; the backend must have a
  // resident grid clamped to clamp_log_odds.
  kBackend,
};

// GridResidence::kBackend: when a batch's changed chunks come back to the WorldGrid.
enum class ResidentReadBack {
  // The copy is queued after the batch's draws and collected at the next batch (after
  // its draws are queued) or at syncResident(), whichever comes first: the backend
  // draws while the last batch is read and the caller goes on. The WorldGrid lags the
  // backend's grid by at most one batch until syncResident().
  kPipelined,
  // Each batch waits for its own copy: the WorldGrid holds every batch on return.
  kSynchronous,
};

struct GridFuserOptions {
  double cell_m = 0.05;
  float clamp_log_odds = 7.0f;        // |L| limit so the map stays responsive (paper 002)
  double max_footprint_cells = 16e6;  // refuses models whose footprint would exceed this
  double safety_radius_m = 0.0;       // worst-case occupancy within this radius of each sensor; 0 = off
  // Stamps are judged against the sensor's own last fused stamp (docs/reliability.md):
  // one going back, or jumping ahead by more than max_stamp_step_s times the
  // sequence numbers it advanced (1 for the next model), is rejected,
  // unless stamp_rebase_samples such samples in a row agree with each other (the
  // sensor's clock was stepped): the last of them is fused and becomes the new base.
  double max_stamp_step_s = 3600.0;
  int stamp_rebase_samples = 5;
  // Fusion split by region (fusion/ShardPartition.h): only the chunks this shard owns
  // are written, and a model whose footprint touches none of them is counted as
  // foreign and not warped. With the cpu, sampling and exact backends only the rows of
  // the super-tiles this shard owns are warped (GridFuser::prepare says why not the
  // others). nullopt or a shard count of 1: unsharded, at no cost.
  std::optional<ShardPartitionOptions> shard;
  GridResidence residence = GridResidence::kHost;
  // kBackend: side of the resident square (cells, a multiple of 64 in [64, 16384]):
  // 4096 cells is 204.8 m at 5 cm, room for an 80 m laser's footprint around a
  // vehicle 20 m from the square's centre.
  int resident_region_cells = 4096;
  // kBackend: a model outside the region moves it only when this many models were
  // added since the last move; sooner (sensors far apart) it goes to the host.
  int resident_min_models_between_moves = 16;
  ResidentReadBack resident_read_back = ResidentReadBack::kPipelined;
  Status validate() const;
};

// Sensor ids as on the wire (idl/SensorModel.idl: string<64>).
inline constexpr size_t kMaxSensorIdChars = 64;
// Poses farther from the world origin are rejected: 1e7 m holds UTM northings, and
// beyond it cell indices overflow (UB) and 32-bit chunk keys wrap.
inline constexpr double kMaxWorldCoordinateM = 1e7;
inline bool WithinWorld(const Pose2& p) {
  return std::abs(p.x_m) <= kMaxWorldCoordinateM && std::abs(p.y_m) <= kMaxWorldCoordinateM;
}
// The grid's cell sizes fusion takes (GridFuserOptions::cell_m).
inline constexpr double kMinGridCellM = 1e-3, kMaxGridCellM = 10.0;

struct SensorCounters {
  uint64_t fused = 0;
  uint64_t rejected = 0;
  uint64_t out_of_order = 0;  // sequence not above the last fused one (dropped)
  uint64_t bad_stamp = 0;     // negative, going back or jumping ahead (dropped)
  uint64_t stamp_rebases = 0; // times its clock was taken to have stepped (GridFuserOptions)
  uint64_t foreign = 0;       // accepted, but its footprint touches no chunk of this shard: not warped
  int stamp_streak = 0;       // samples in a row that failed the stamp rule
  int64_t streak_last_stamp_ns = 0;
  uint64_t streak_last_sequence = 0;  // of the last sample that failed the stamp rule
  uint64_t last_sequence = 0;
  int64_t last_stamp_ns = 0;
  Pose2 last_T_world_vehicle;  // of the last fused sample (the rolling window follows it)
};

struct FuserCounters {
  uint64_t fused = 0;
  uint64_t rejected = 0;
  uint64_t cells_updated = 0;
  uint64_t cells_warped = 0;  // cells the warps wrote (SparsePatch values), before a shard's clip
  uint64_t chunks_evicted = 0;
  // GridResidence::kBackend: models added on the backend's grid, models it could not
  // take (warped and added on the host instead), region loads, and batch failures
  // (the backend failed: the batch's models rejected, the region reloaded).
  uint64_t resident_models = 0;
  uint64_t resident_host_fallbacks = 0;
  uint64_t resident_region_loads = 0;
  uint64_t resident_batch_failures = 0;
  // Region loads that kept the overlap with the last square on the backend (moveGrid)
  // and wrote only the rest from the WorldGrid.
  uint64_t resident_region_moves = 0;
  // Pipelined read-back (ResidentReadBack::kPipelined): models reported fused whose
  // cells a failed read-back kept from the WorldGrid (the backend failed after done()).
  uint64_t resident_models_unread = 0;
  // Samples that passed every rule but whose footprint touches no chunk of this shard
  // (GridFuserOptions::shard): skipped before the warp, not counted as fused. They
  // still advance their sensor's sequence and stamp, as in every other shard, so that
  // all shards judge the sensor's next sample alike.
  uint64_t foreign = 0;
};

// One sample's update as computed off the fusing thread (GridFuser::fuseBatch):
// everything of fuse() that depends on the sample alone (footprint, warp, safety
// radius, NaN check), kept until the sample's turn to be added.
struct PreparedUpdate {
  struct SafetyCell {  // a worst-case value outside the warp's runs
    int64_t ix, iy;
    float value;
  };
  bool warped = false;         // false: a check on the sample alone failed; the commit rejects it
  bool empty_footprint = false;
  bool foreign = false;        // sharded: the footprint touches no chunk of this shard (not warped)
  std::optional<Error> error;  // footprint too large, warp failed, NaN update
  SparsePatch sparse;
  // Sharded, warped band by band (ShardPartition::ownedBands): bands[0, band_count)
  // hold the update and `sparse` is empty. Bands lie in distinct rows, bottom to top,
  // so together they are sorted as one SparsePatch would be; kept apart, they need no copy.
  std::vector<SparsePatch> bands;
  size_t band_count = 0;
  std::vector<SafetyCell> safety;
  uint64_t cells_warped = 0;          // values the warps wrote, before the clip
  std::vector<CellRun> clip_scratch;  // sharded: the runs before the clip, kept for its memory
  std::vector<CellBounds> band_bounds;  // sharded: ShardPartition::ownedBands's, kept likewise
};

// What fuseBatch() fuses as item i: the sample (valid until done(i) returns), or the
// caller's own error for it (a sample that could not be decoded), which goes to done()
// unchanged, the fuser's counters untouched. Called on a lane thread.
using BatchSource = std::function<Expected<const SensorModelSample*>(size_t item)>;
// Called on the calling thread, in item order, right after item i is in the grid
// (or was rejected): sample is null when the source gave an error.
using BatchDone = std::function<void(size_t item, const SensorModelSample* sample, const Status& status)>;

class GridFuser {
 public:
  GridFuser(GridFuserOptions options, std::unique_ptr<WarpBackend> backend);
  // Several lanes: fuseBatch() warps that many samples at once, one per lane (each
  // backend is used by one thread at a time, lane 0 by the calling thread). The
  // backends must give the same results (the same kind), so that the grid does not
  // depend on which lane warped which sample.
  GridFuser(GridFuserOptions options, std::vector<std::unique_ptr<WarpBackend>> lanes);
  ~GridFuser();
  GridFuser(GridFuser&&) noexcept;
  GridFuser& operator=(GridFuser&&) noexcept;

  // Warps and adds one model. A sample that is invalid, out of order for its
  // sensor, or would produce non-finite updates is rejected whole (the grid is
  // untouched) with an error saying why; counters say how many.
  Status fuse(const SensorModelSample& sample);

  // The same as fuse() on items 0..count-1 in order — the same grid, counters and
  // errors, whatever the lane count — but the part that depends on a sample alone
  // (decode by the source, footprint, warp) runs for several samples at once, one per
  // lane, while the calling thread adds them to the grid in order (the add and the
  // sequence and stamp rules need the previous samples). Items of one sensor may
  // repeat. done(i) comes as soon as item i is in the grid, so a sample's latency
  // does not wait for the rest of its batch.
  //
  // Timing (fusion/StageTimes.h): the calling thread's time goes to caller_laps when
  // given (decode, warp, add, lane waits, and queue for the rest, done() included);
  // the other lanes' decode and warp go to laneStageTimes(), and every warped
  // sample's warp time to warpTimesMs().
  void fuseBatch(size_t count, const BatchSource& source, const BatchDone& done, StageLaps* caller_laps = nullptr);
  int laneCount() const { return static_cast<int>(lanes_.size()); }
  // Decode and warp on lanes 1..n-1 (threads of the fuser), summed.
  const StageTimes& laneStageTimes() const { return lane_times_; }
  // Warp time per warped sample (ms), whichever lane warped it.
  const LatencyHistogram& warpTimesMs() const { return warp_ms_; }
  // CPU time of lanes 1..n-1's threads so far, summed (0 with one lane); nullopt
  // when a thread's CPU clock cannot be read.
  std::optional<int64_t> laneThreadsCpuNs() const;

  // Drops the chunks whose centre is farther than radius_m from every anchor (world
  // frame, metres: the vehicles fusion hears), except chunks changed since the last
  // grid().takeDirty() (they are not published yet). Returns the chunks dropped.
  // Cheap to call often: the grid is only rebuilt once min_evictable chunks qualify.
  // No anchor: nothing is dropped.
  struct EvictAnchor {
    double x_m = 0.0, y_m = 0.0;
  };
  std::vector<ChunkKey> evictChunksFarFrom(std::span<const EvictAnchor> anchors, double radius_m,
                                           size_t min_evictable = 1);
  // The same with one anchor.
  std::vector<ChunkKey> evictChunksFarFrom(double x_m, double y_m, double radius_m, size_t min_evictable = 1) {
    const EvictAnchor a{x_m, y_m};
    return evictChunksFarFrom(std::span<const EvictAnchor>(&a, 1), radius_m, min_evictable);
  }

  // GridResidence::kBackend with ResidentReadBack::kPipelined: the last batch's
  // changed chunks may still be on their way to the WorldGrid. syncResident() waits
  // for them and writes them in (marking their chunks dirty), so that grid() holds
  // every model done() reported; call it before reading grid() to publish. A no-op
  // otherwise. An error: the backend failed; those models' cells are not in the
  // WorldGrid (counted in resident_models_unread) and the region is loaded afresh.
  Status syncResident();

  WorldGrid& grid() { return grid_; }
  const WorldGrid& grid() const { return grid_; }
  const FuserCounters& counters() const { return counters_; }
  const std::map<std::string, SensorCounters>& sensors() const { return sensors_; }
  const WarpBackend& backend() const { return *lanes_.front(); }
  const GridFuserOptions& options() const { return options_; }
  // The shard this fuser writes; null when unsharded (no shard, or a count of 1).
  const ShardPartition* shard() const { return shard_ ? &*shard_ : nullptr; }

 private:
  class LanePool;
  // The checks of fuse() in its order, up to the warp (state of the sample's sensor
  // included); on success *sc is the sensor's counters.
  std::optional<Error> admit(const SensorModelSample& sample, SensorCounters** sc);
  // The part of fuse() that depends on the sample alone; thread-safe for distinct lanes.
  void prepare(const SensorModelSample& sample, WarpBackend& backend, PreparedUpdate& out) const;
  // Adds an admitted sample's prepared update (or rejects it with the update's error).
  Status apply(const SensorModelSample& sample, SensorCounters& sc, const PreparedUpdate& update);
  Status commit(const SensorModelSample& sample, const PreparedUpdate& update);
  // Sharded: warps the footprint's bands this shard owns (some), or all of it, and
  // clips the result to this shard's chunks; the same checks as prepare()'s.
  void prepareShard(const SensorModelSample& sample, WarpBackend& backend, const Pose2& T_world_sensor,
                    const CellBounds& footprint, PreparedUpdate& out) const;
  // Worst-case cells within safety_radius_m of the sensor and in `bounds`: in place in
  // `patch`'s runs, appended to `safety` outside them.
  void applySafetyRadius(const SensorModelSample& sample, const Pose2& T_world_sensor, const CellBounds& bounds,
                         SparsePatch& patch, std::vector<PreparedUpdate::SafetyCell>& safety) const;
  // GridResidence::kBackend (fusion/GridFuserResident.cc).
  void fuseBatchResident(size_t count, const BatchSource& source, const BatchDone& done, StageLaps& laps);
  // Loads the square around `around` from the WorldGrid onto the backend.
  Status loadResidentRegion(const CellBounds& around);
  // Copies the chunks the models changed (this shard's) back into the WorldGrid: at
  // once (kSynchronous), or started here and written at syncResident() (kPipelined).
  Status readBackResident(std::span<const CellBounds> changed, size_t models);
  // Writes read-back chunk values into the WorldGrid where they differ from it.
  void writeReadBack(const std::vector<ChunkKey>& keys, const std::vector<GridPatch>& patches);
  // Writes the WorldGrid's cells of `bounds` (inside the region) to the backend.
  Status writeResident(const CellBounds& bounds);
  GridFuserOptions options_;
  ResidentGrid* resident_ = nullptr;  // kBackend: the lane's grid
  CellBounds resident_region_;        // empty: nothing loaded (or a failure dropped it)
  uint64_t models_since_load_ = 0;
  // kPipelined: the chunks of the read-back in flight and how many models it holds.
  std::vector<ChunkKey> readback_keys_;
  size_t readback_models_ = 0;
  bool readback_pending_ = false;
  std::optional<ShardPartition> shard_;  // only when sharded: the unsharded path never asks it
  std::vector<std::unique_ptr<WarpBackend>> lanes_;
  std::unique_ptr<LanePool> pool_;   // lanes_.size() - 1 threads; none with one lane
  WorldGrid grid_;
  PreparedUpdate scratch_;           // fuse()'s update, kept for its memory
  std::vector<PreparedUpdate> batch_;  // fuseBatch()'s, one per item, kept likewise
  // When item i's decode started, ended, and its warp ended (monotonic), and its lane.
  struct ItemTimes {
    int64_t start_ns = 0, decoded_ns = 0, warped_ns = 0;
    int lane = 0;
    bool warped = false;
  };
  std::vector<ItemTimes> item_times_;
  StageTimes lane_times_;
  LatencyHistogram warp_ms_;
  FuserCounters counters_;
  std::map<std::string, SensorCounters> sensors_;
};

// The worst case (largest log-odds) of the model's polar cells that a k x k
// lattice of points in world cell (ix, iy) falls in; false when no point falls in
// the model's field of view. Exposed for tests.
bool WorstCaseInCell(const PolarModel& model, const Pose2& T_world_sensor, double cell_m, int64_t ix, int64_t iy,
                     int lattice, float* worst);

}  // namespace tessera
