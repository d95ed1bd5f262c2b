#include "fusion/GridFuser.h"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <string_view>
#include <thread>
#include <unordered_set>

#include "core/Check.h"
#include "core/Clock.h"
#include "core/Utf8.h"
#include "fusion/ThreadCpu.h"

namespace tessera {

Status GridFuserOptions::validate() const {
  if (!(cell_m >= kMinGridCellM && cell_m <= kMaxGridCellM))
    return MakeError(ErrorKind::kInvalidArgument, "cell_m must be in [0.001, 10] m");
  if (!(clamp_log_odds > 0.0f && std::isfinite(clamp_log_odds)))
    return MakeError(ErrorKind::kInvalidArgument, "clamp_log_odds must be finite and > 0");
  if (!(max_footprint_cells >= 1.0)) return MakeError(ErrorKind::kInvalidArgument, "max_footprint_cells must be >= 1");
  if (!(safety_radius_m >= 0.0 && safety_radius_m <= 100.0))
    return MakeError(ErrorKind::kInvalidArgument, "safety_radius_m must be in [0, 100] m");
  if (!(max_stamp_step_s > 0.0 && max_stamp_step_s <= 1e9))
    return MakeError(ErrorKind::kInvalidArgument, "max_stamp_step_s must be in ]0, 1e9] s");
  if (stamp_rebase_samples < 2) return MakeError(ErrorKind::kInvalidArgument, "stamp_rebase_samples must be >= 2");
  if (shard)
    if (auto s = shard->validate(); !s) return s;
  if (resident_region_cells < WorldGrid::kChunkCells || resident_region_cells > 16384 ||
      resident_region_cells % WorldGrid::kChunkCells != 0)
    return MakeError(ErrorKind::kInvalidArgument, "resident_region_cells must be a multiple of 64 in [64, 16384]");
  if (resident_min_models_between_moves < 0)
    return MakeError(ErrorKind::kInvalidArgument, "resident_min_models_between_moves must be >= 0");
  return OkStatus();
}

namespace {

// The stamp rule (docs/reliability.md, "Timestamps"): relative to the sensor's own
// last fused stamp, never to fusion's clock, so replays and sensors whose clock is
// not synchronised work. A stamp may repeat but not go back, and may not jump ahead
// by more than max_stamp_step_s. A run of stamp_rebase_samples samples that agree
// with each other but not with the base means the sensor's clock was stepped (NTP
// after boot): the last of them is fused and becomes the base, so a sensor is never
// locked out, while a lone wild stamp is rejected. The step allowed grows with the
// sequence numbers between the two samples (`sequence_step`, at least 1): a fusion
// shard sees a sensor again after every model of its drive elsewhere went to other
// shards, and that absence is no wild stamp.
std::optional<Error> CheckStamp(SensorCounters& sc, int64_t stamp_ns, uint64_t sequence_step,
                                const GridFuserOptions& o) {
  const double max_step_ns = o.max_stamp_step_s * 1e9 * static_cast<double>(std::max<uint64_t>(sequence_step, 1));
  const int64_t step = stamp_ns - sc.last_stamp_ns;  // both >= 0: no overflow
  if (step >= 0 && static_cast<double>(step) <= max_step_ns) {
    sc.stamp_streak = 0;
    return std::nullopt;
  }
  const int64_t streak_step = stamp_ns - sc.streak_last_stamp_ns;
  const bool continues = sc.stamp_streak > 0 && streak_step >= 0 && static_cast<double>(streak_step) <= max_step_ns;
  sc.stamp_streak = continues ? sc.stamp_streak + 1 : 1;
  sc.streak_last_stamp_ns = stamp_ns;
  if (sc.stamp_streak >= o.stamp_rebase_samples) {
    sc.stamp_streak = 0;
    ++sc.stamp_rebases;
    return std::nullopt;
  }
  ++sc.bad_stamp;
  const std::string seconds = std::to_string(std::abs(static_cast<double>(step)) * 1e-9);
  if (step < 0)
    return MakeError(ErrorKind::kInconsistent, "stamp_ns " + std::to_string(stamp_ns) + " is " + seconds +
                                                   " s before the sensor's last fused stamp: out of order");
  return MakeError(ErrorKind::kOutOfRange, "stamp_ns " + std::to_string(stamp_ns) + " is " + seconds +
                                               " s after the sensor's last fused stamp, more than max_stamp_step_s");
}

}  // namespace

// Lanes 1..n-1 of fuseBatch(): threads that each run one function per batch (the
// caller is lane 0). Owns nothing of the fuser, so a moved fuser keeps working.
class GridFuser::LanePool {
 public:
  explicit LanePool(int lanes) {
    for (int lane = 1; lane < lanes; ++lane) workers_.emplace_back([this, lane] { loop(lane); });
  }
  ~LanePool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (std::thread& t : workers_) t.join();
  }
  // Calls task(lane) on every worker lane, returns at once; wait() returns when all are done.
  void start(const std::function<void(int)>* task) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      task_ = task;
      busy_ = static_cast<int>(workers_.size());
      ++generation_;
    }
    wake_.notify_all();
  }
  std::optional<int64_t> cpuNs() {
    int64_t sum = 0;
    for (std::thread& t : workers_) {
      const std::optional<int64_t> ns = ThreadCpuNs(t.native_handle());
      if (!ns) return std::nullopt;
      sum += *ns;
    }
    return sum;
  }
  void wait() {
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return busy_ == 0; });
    task_ = nullptr;
  }

 private:
  void loop(int lane) {
    uint64_t seen = 0;
    for (;;) {
      const std::function<void(int)>* task = nullptr;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        task = task_;
      }
      (*task)(lane);
      std::lock_guard<std::mutex> lock(mutex_);
      if (--busy_ == 0) done_.notify_one();
    }
  }
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(int)>* task_ = nullptr;
  uint64_t generation_ = 0;
  int busy_ = 0;
  bool stop_ = false;
};

namespace {
std::vector<std::unique_ptr<WarpBackend>> OneLane(std::unique_ptr<WarpBackend> backend) {
  std::vector<std::unique_ptr<WarpBackend>> lanes;
  lanes.push_back(std::move(backend));
  return lanes;
}
}  // namespace

GridFuser::GridFuser(GridFuserOptions options, std::unique_ptr<WarpBackend> backend)
    : GridFuser(options, OneLane(std::move(backend))) {}

GridFuser::GridFuser(GridFuserOptions options, std::vector<std::unique_ptr<WarpBackend>> lanes)
    : options_(options), lanes_(std::move(lanes)), grid_(options.cell_m) {
  TESSERA_CHECK(options_.validate().ok());
  if (options_.shard && options_.shard->shard_count > 1) shard_.emplace(*options_.shard);
  TESSERA_CHECK(!lanes_.empty());
  for (const auto& b : lanes_) TESSERA_CHECK(b != nullptr && b->name() == lanes_.front()->name());
  if (lanes_.size() > 1) pool_ = std::make_unique<LanePool>(static_cast<int>(lanes_.size()));
  if (options_.residence == GridResidence::kBackend) {
    TESSERA_CHECK(lanes_.size() == 1);
    resident_ = lanes_.front()->residentGrid();
    TESSERA_CHECK(resident_ != nullptr);
    TESSERA_CHECK(resident_->clampLogOdds() == options_.clamp_log_odds);
    models_since_load_ = static_cast<uint64_t>(options_.resident_min_models_between_moves);
  }
}

GridFuser::~GridFuser() = default;
GridFuser::GridFuser(GridFuser&&) noexcept = default;
GridFuser& GridFuser::operator=(GridFuser&&) noexcept = default;

bool WorstCaseInCell(const PolarModel& model, const Pose2& T_world_sensor, double cell_m, int64_t ix, int64_t iy,
                     int lattice, float* worst) {
  const BeamGeometry& bg = model.beams();
  const RadialGeometry& rg = model.radial();
  const Pose2 T_sensor_world = T_world_sensor.inverse();
  bool any = false;
  float best = -INFINITY;
  for (int sy = 0; sy < lattice; ++sy) {
    for (int sx = 0; sx < lattice; ++sx) {
      const Eigen::Vector2d p_world((static_cast<double>(ix) + (sx + 0.5) / lattice) * cell_m,
                                    (static_cast<double>(iy) + (sy + 0.5) / lattice) * cell_m);
      const Eigen::Vector2d p = T_sensor_world * p_world;
      const double rho = p.norm();
      const double a = std::atan2(p.y(), p.x());
      // Angle from the first beam, in [-half a step, 2 pi - half a step): a fan of any width.
      double d = a - bg.first_angle_rad;
      while (d < -0.5 * std::abs(bg.angle_increment_rad)) d += 2.0 * M_PI;
      while (d >= 2.0 * M_PI - 0.5 * std::abs(bg.angle_increment_rad)) d -= 2.0 * M_PI;
      const int b = bg.angle_increment_rad == 0.0 ? 0 : static_cast<int>(std::lround(d / bg.angle_increment_rad));
      if (b < 0 || b >= bg.beam_count) continue;
      if (std::abs(Pose2::NormalizeAngle(a - bg.angleOf(b))) > 0.5 * bg.beam_aperture_rad) continue;
      // Cell i covers ]first + i*dr, first + (i+1)*dr] (core/PolarModel.h).
      const int i = static_cast<int>(std::ceil((rho - rg.first_range_m) / rg.cell_m)) - 1;
      if (i < 0 || i >= rg.cell_count) continue;
      any = true;
      best = std::max(best, model.at(b, i));
    }
  }
  if (any) *worst = best;
  return any;
}

void GridFuser::applySafetyRadius(const SensorModelSample& sample, const Pose2& T_world_sensor, const CellBounds& fp,
                                  SparsePatch& patch, std::vector<PreparedUpdate::SafetyCell>& safety) const {
  const double r = options_.safety_radius_m, cell = options_.cell_m;
  const int64_t x0 = std::max(fp.min_x, static_cast<int64_t>(std::floor((T_world_sensor.x_m - r) / cell)));
  const int64_t x1 = std::min(fp.max_x, static_cast<int64_t>(std::floor((T_world_sensor.x_m + r) / cell)) + 1);
  const int64_t y0 = std::max(fp.min_y, static_cast<int64_t>(std::floor((T_world_sensor.y_m - r) / cell)));
  const int64_t y1 = std::min(fp.max_y, static_cast<int64_t>(std::floor((T_world_sensor.y_m + r) / cell)) + 1);
  // 4 x 4 points per cell: a polar cell narrower than a quarter of a grid cell can
  // be missed, which at 0.5 degree beams happens only within ~1.4 m at 5 cm cells.
  constexpr int kLattice = 4;
  std::vector<CellRun>& runs = patch.runs;
  for (int64_t iy = y0; iy < y1; ++iy) {
    // The runs of this row (sorted by row, then x).
    auto first = std::lower_bound(runs.begin(), runs.end(), iy, [](const CellRun& a, int64_t y) { return a.iy < y; });
    for (int64_t ix = x0; ix < x1; ++ix) {
      const double dx = (static_cast<double>(ix) + 0.5) * cell - T_world_sensor.x_m;
      const double dy = (static_cast<double>(iy) + 0.5) * cell - T_world_sensor.y_m;
      if (dx * dx + dy * dy > r * r) continue;
      float worst = 0.0f;
      if (!WorstCaseInCell(sample.model, T_world_sensor, cell, ix, iy, kLattice, &worst)) continue;
      // The worst case replaces the warp's value: in place inside a run, as an extra
      // cell (whose warp value was 0) outside every run.
      auto it = first;
      while (it != runs.end() && it->iy == iy && it->x1 <= ix) ++it;
      if (it != runs.end() && it->iy == iy && it->x0 <= ix) {
        patch.values[it->offset + static_cast<size_t>(ix - it->x0)] = worst;
      } else if (worst != 0.0f) {
        safety.push_back({ix, iy, worst});
      }
    }
  }
}

namespace {

Error Rejected(const SensorModelSample& sample, Error e) {
  e.message = "sensor '" + sample.sensor_id + "' seq " + std::to_string(sample.sequence) + ": " + e.message;
  return e;
}

// Ids are shown to people and written as JSON: text, not any bytes.
bool IdIsValid(const SensorModelSample& s) {
  return !s.sensor_id.empty() && s.sensor_id.size() <= kMaxSensorIdChars && IsUtf8(s.sensor_id);
}

// The checks on the sample alone, in fuse()'s order (after the sequence rule, which
// needs the sensor's state); nullopt when it passes them.
std::optional<Error> PoseError(const SensorModelSample& sample) {
  if (!sample.T_world_vehicle.isFinite() || !sample.T_vehicle_sensor.isFinite())
    return MakeError(ErrorKind::kInvalidArgument, "non-finite pose");
  // Beyond this the footprint's cell indices overflow (UB) and chunk keys wrap.
  for (const Pose2& p : {sample.T_world_vehicle, sample.T_world_sensor()})
    if (!WithinWorld(p))
      return MakeError(ErrorKind::kOutOfRange, "pose (" + std::to_string(p.x_m) + ", " + std::to_string(p.y_m) +
                                                   ") m is more than 1e7 m from the world origin");
  return std::nullopt;
}

// Whether a backend gives every cell of a window the value it has in a warp of the
// whole footprint when the window holds some of the footprint's rows and starts at its
// left edge (ShardPartition::ownedBands): cpu computes a row's cell centres from the
// window's left edge and the cell's row (an integer sum, exact), sampling likewise row
// by row, and exact sums each cell's overlaps relative to the sensor's cell, in the
// same order whatever the window. Not a window per owned super-tile: one that starts
// further right moves the cpu walk's starting point, which changes a few cells in a
// million in the last bit (tests/fusion/FusionServiceShardTest.cc). line walks its rays
// from the window's corner and gl rasterises the window, so they warp the whole
// footprint and the result is clipped.
bool WarpsBandsExactly(std::string_view backend) {
  return backend == "cpu" || backend == "sampling" || backend == "exact";
}

}  // namespace

std::optional<Error> GridFuser::admit(const SensorModelSample& sample, SensorCounters** out_sc) {
  // Validation (docs/reliability.md): a sample rejected here leaves the grid and its
  // sensor's sequence and time base as they were; only counters change.
  if (!IdIsValid(sample)) {
    ++counters_.rejected;  // before sensors_[]: a bad id must not become a sensor
    if (sample.sensor_id.empty() || sample.sensor_id.size() > kMaxSensorIdChars)
      return MakeError(ErrorKind::kInvalidArgument, "sensor id must have 1.." + std::to_string(kMaxSensorIdChars) +
                                                        " characters, got " + std::to_string(sample.sensor_id.size()));
    return MakeError(ErrorKind::kInvalidArgument, "sensor id '" + sample.sensor_id + "' is not UTF-8");
  }
  SensorCounters& sc = sensors_[sample.sensor_id];
  auto reject = [&](Error e) -> std::optional<Error> {
    ++sc.rejected;
    ++counters_.rejected;
    return Rejected(sample, std::move(e));
  };
  // Sequence 1 after a later one starts a new incarnation of the sensor process (it
  // restarted), with a new time base. A 1 right after a 1 is a duplicate. A foreign
  // sample (sharded) sets the sensor's sequence and stamp as a fused one does.
  const bool seen = sc.fused > 0 || sc.foreign > 0;
  const bool restart = seen && sample.sequence == 1 && sc.last_sequence > 1;
  if (seen && !restart && sample.sequence <= sc.last_sequence) {
    ++sc.out_of_order;
    return reject(MakeError(ErrorKind::kInconsistent, "sequence not above the last fused (" +
                                                          std::to_string(sc.last_sequence) + "): duplicate or out of order"));
  }
  if (auto e = PoseError(sample)) return reject(*e);
  if (sample.stamp_ns < 0) {
    ++sc.bad_stamp;
    return reject(MakeError(ErrorKind::kOutOfRange, "negative stamp_ns " + std::to_string(sample.stamp_ns)));
  }
  if (restart) sc.streak_last_sequence = 0;
  if (seen && !restart) {
    // Counted from the last sample judged, fused or refused: a run of wild stamps
    // must not widen its own allowance.
    const uint64_t base = std::max(sc.last_sequence, sc.streak_last_sequence);
    if (auto e = CheckStamp(sc, sample.stamp_ns, sample.sequence > base ? sample.sequence - base : 1, options_)) {
      sc.streak_last_sequence = sample.sequence;
      return reject(*e);
    }
  }
  if (auto s = sample.model.beams().validate(); !s) return reject(s.error());
  if (auto s = sample.model.radial().validate(); !s) return reject(s.error());
  *out_sc = &sc;
  return std::nullopt;
}

void GridFuser::prepare(const SensorModelSample& sample, WarpBackend& backend, PreparedUpdate& out) const {
  out.warped = false;
  out.empty_footprint = false;
  out.foreign = false;
  out.error.reset();
  out.safety.clear();
  out.band_count = 0;
  out.cells_warped = 0;
  // A sample that fails a check on itself alone is rejected by admit() whatever its
  // sensor's state: no work for it.
  if (!IdIsValid(sample) || PoseError(sample) || sample.stamp_ns < 0 || !sample.model.beams().validate() ||
      !sample.model.radial().validate())
    return;
  out.warped = true;
  const Pose2 T_world_sensor = sample.T_world_sensor();
  const CellBounds fp = ModelFootprint(sample.model, T_world_sensor, options_.cell_m);
  if (fp.empty()) {
    // Sharded, a model that can touch no cell touches no shard either: foreign to all.
    (shard_ ? out.foreign : out.empty_footprint) = true;
    return;
  }
  const double cells = static_cast<double>(fp.max_x - fp.min_x) * static_cast<double>(fp.max_y - fp.min_y);
  if (cells > options_.max_footprint_cells) {
    out.error = MakeError(ErrorKind::kOutOfRange,
                          "footprint of " + std::to_string(cells) + " cells exceeds max_footprint_cells");
    return;
  }
  if (shard_) {
    out.sparse.clear(options_.cell_m);
    prepareShard(sample, backend, T_world_sensor, fp, out);
    return;
  }
  // Sparse: the backend writes only the cells it may touch, and the add costs one
  // chunk lookup per chunk and 64-row band (WorldGrid::addRuns), not one per cell.
  if (auto s = backend.warpSparse(sample.model, T_world_sensor, fp, options_.cell_m, out.sparse); !s) {
    out.error = s.error();
    return;
  }
  out.cells_warped = out.sparse.values.size();
  if (options_.safety_radius_m > 0.0) applySafetyRadius(sample, T_world_sensor, fp, out.sparse, out.safety);
  // Check everything before touching the grid: one bad value must not half-apply a scan.
  for (float v : out.sparse.values)
    if (std::isnan(v)) {
      out.error = MakeError(ErrorKind::kInvalidArgument, "model produced NaN updates");
      return;
    }
}

void GridFuser::prepareShard(const SensorModelSample& sample, WarpBackend& backend, const Pose2& T_world_sensor,
                             const CellBounds& fp, PreparedUpdate& out) const {
  // After the footprint's own check, so that every shard rejects the same oversized
  // model; before the warp, which is what a foreign model saves.
  shard_->ownedBands(fp, out.band_bounds);
  if (out.band_bounds.empty()) {
    out.foreign = true;
    return;
  }
  if (!WarpsBandsExactly(backend.name())) out.band_bounds.assign(1, fp);
  if (out.bands.size() < out.band_bounds.size()) out.bands.resize(out.band_bounds.size());
  for (size_t i = 0; i < out.band_bounds.size(); ++i) {
    SparsePatch& band = out.bands[i];
    if (auto s = backend.warpSparse(sample.model, T_world_sensor, out.band_bounds[i], options_.cell_m, band); !s) {
      out.error = s.error();
      return;
    }
    out.cells_warped += band.values.size();
    if (options_.safety_radius_m > 0.0) applySafetyRadius(sample, T_world_sensor, out.band_bounds[i], band, out.safety);
    // The check sees the cells warped here only: a model whose NaN lies in another
    // shard's rows is rejected there and fused here (the unsharded fuser rejects it).
    for (float v : band.values)
      if (std::isnan(v)) {
        out.error = MakeError(ErrorKind::kInvalidArgument, "model produced NaN updates");
        return;
      }
    // Only this shard's chunks are written (and so created).
    shard_->clipRuns(band.runs, out.clip_scratch);
    std::swap(band.runs, out.clip_scratch);
  }
  out.band_count = out.band_bounds.size();
  out.safety.erase(std::remove_if(out.safety.begin(), out.safety.end(),
                                  [&](const PreparedUpdate::SafetyCell& c) { return !shard_->ownsCell(c.ix, c.iy); }),
                   out.safety.end());
}

Status GridFuser::apply(const SensorModelSample& sample, SensorCounters& sc, const PreparedUpdate& u) {
  TESSERA_CHECK(u.warped);  // admit() passed, so did prepare()'s checks
  if (u.foreign) {
    ++sc.foreign;
    ++counters_.foreign;
  } else {
    counters_.cells_warped += u.cells_warped;
    if (!u.empty_footprint) {
      if (u.error) {
        ++sc.rejected;
        ++counters_.rejected;
        return Rejected(sample, *u.error);
      }
      // addRuns clamps, so +-inf (a probability of exactly 0 or 1) lands on +-clamp.
      counters_.cells_updated +=
          grid_.addRuns(u.sparse.runs.data(), u.sparse.runs.size(), u.sparse.values.data(), options_.clamp_log_odds);
      for (size_t i = 0; i < u.band_count; ++i) {
        const SparsePatch& band = u.bands[i];
        counters_.cells_updated +=
            grid_.addRuns(band.runs.data(), band.runs.size(), band.values.data(), options_.clamp_log_odds);
      }
      for (const PreparedUpdate::SafetyCell& c : u.safety) {
        grid_.add(c.ix, c.iy, c.value, options_.clamp_log_odds);
        ++counters_.cells_updated;
      }
    }
    ++sc.fused;
    ++counters_.fused;
  }
  sc.last_sequence = sample.sequence;
  sc.last_stamp_ns = sample.stamp_ns;
  sc.last_T_world_vehicle = sample.T_world_vehicle;
  return OkStatus();
}

Status GridFuser::fuse(const SensorModelSample& sample) {
  if (resident_ != nullptr) {
    // One item through the backend's grid, so that the two copies stay one map.
    Status st = OkStatus();
    fuseBatch(
        1, [&](size_t) -> Expected<const SensorModelSample*> { return &sample; },
        [&](size_t, const SensorModelSample*, const Status& s) { st = s; });
    return st;
  }
  SensorCounters* sc = nullptr;
  if (auto e = admit(sample, &sc)) return *e;
  prepare(sample, *lanes_.front(), scratch_);
  return apply(sample, *sc, scratch_);
}

Status GridFuser::commit(const SensorModelSample& sample, const PreparedUpdate& update) {
  SensorCounters* sc = nullptr;
  if (auto e = admit(sample, &sc)) return *e;
  return apply(sample, *sc, update);
}

std::optional<int64_t> GridFuser::laneThreadsCpuNs() const {
  if (!pool_) return 0;
  return pool_->cpuNs();
}

void GridFuser::fuseBatch(size_t count, const BatchSource& source, const BatchDone& done, StageLaps* caller_laps) {
  if (count == 0) return;
  if (resident_ != nullptr) {
    StageLaps untimed;
    fuseBatchResident(count, source, done, caller_laps != nullptr ? *caller_laps : untimed);
    return;
  }
  if (batch_.size() < count) batch_.resize(count);
  if (item_times_.size() < count) item_times_.resize(count);
  StageLaps untimed;  // the caller's time when it does not ask for it
  StageLaps& laps = caller_laps != nullptr ? *caller_laps : untimed;
  // Per item: the source's answer, and whether its update is ready to be added.
  std::vector<std::optional<Expected<const SensorModelSample*>>> items(count);
  std::vector<char> ready(count, 0);
  std::mutex mutex;
  std::condition_variable ready_cv;
  size_t next = 0;  // the next item to prepare (under mutex)
  auto take = [&]() -> std::optional<size_t> {
    std::lock_guard<std::mutex> lock(mutex);
    if (next >= count) return std::nullopt;
    return next++;
  };
  // Three clock reads per item; what they measure is added up on this thread (the
  // other lanes' at the item's turn), so no lane shares a counter.
  auto prepareItem = [&](size_t i, int lane) {
    ItemTimes& t = item_times_[i];
    t.lane = lane;
    t.start_ns = MonotonicClockNs();
    Expected<const SensorModelSample*> got = source(i);
    t.decoded_ns = MonotonicClockNs();
    t.warped = false;
    t.warped_ns = t.decoded_ns;
    if (got && *got != nullptr) {
      PreparedUpdate& u = batch_[i];
      prepare(**got, *lanes_[static_cast<size_t>(lane)], u);
      t.warped_ns = MonotonicClockNs();
      t.warped = u.warped && !u.empty_footprint && !u.foreign;  // a warp ran (the histogram holds only those)
    }
    {
      std::lock_guard<std::mutex> lock(mutex);
      items[i].emplace(std::move(got));
      ready[i] = 1;
    }
    ready_cv.notify_all();
  };
  const std::function<void(int)> worker = [&](int lane) {
    while (auto i = take()) prepareItem(*i, lane);
  };
  if (pool_) pool_->start(&worker);
  // Lane 0 (this thread) adds items in order as soon as they are ready, and
  // prepares the next one itself while the item due is not.
  for (size_t due = 0; due < count;) {
    bool is_ready;
    {
      std::lock_guard<std::mutex> lock(mutex);
      is_ready = ready[due] != 0;
    }
    if (!is_ready) {
      if (auto i = take()) {
        const ItemTimes& t = item_times_[*i];
        prepareItem(*i, 0);
        laps.lap(FusionStage::kQueue, t.start_ns);
        laps.lap(FusionStage::kDecode, t.decoded_ns);
        laps.lap(FusionStage::kWarp, t.warped_ns);
        continue;
      }
      laps.lap(FusionStage::kQueue, MonotonicClockNs());
      std::unique_lock<std::mutex> lock(mutex);
      ready_cv.wait(lock, [&] { return ready[due] != 0; });
      lock.unlock();
      laps.lap(FusionStage::kLaneWait, MonotonicClockNs());
    }
    const ItemTimes& t = item_times_[due];  // written before ready[due], under the mutex
    if (t.lane != 0) {
      lane_times_.add(FusionStage::kDecode, t.decoded_ns - t.start_ns);
      lane_times_.add(FusionStage::kWarp, t.warped_ns - t.decoded_ns);
    }
    if (t.warped) warp_ms_.add(static_cast<double>(t.warped_ns - t.decoded_ns) * 1e-6);
    const Expected<const SensorModelSample*>& got = *items[due];
    if (!got) {
      done(due, nullptr, got.error());
    } else if (*got == nullptr) {
      done(due, nullptr, OkStatus());
    } else {
      laps.lap(FusionStage::kQueue, MonotonicClockNs());
      const Status st = commit(**got, batch_[due]);
      laps.lap(FusionStage::kAdd, MonotonicClockNs());
      done(due, *got, st);
    }
    ++due;
  }
  laps.lap(FusionStage::kQueue, MonotonicClockNs());
  if (pool_) {
    pool_->wait();
    laps.lap(FusionStage::kLaneWait, MonotonicClockNs());
  }
}

std::vector<ChunkKey> GridFuser::evictChunksFarFrom(std::span<const EvictAnchor> anchors, double radius_m,
                                                   size_t min_evictable) {
  if (anchors.empty()) return {};
  // A read-back in flight would bring evicted chunks back: it goes in first (a failure
  // is counted and drops the region, which is then not written below).
  if (resident_ != nullptr) (void)syncResident();
  const std::vector<ChunkKey> dirty = grid_.takeDirty();
  const std::unordered_set<ChunkKey, ChunkKeyHash> dirty_set(dirty.begin(), dirty.end());
  const double chunk_m = WorldGrid::kChunkCells * options_.cell_m;
  std::vector<ChunkKey> evict;
  grid_.forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk&) {
    if (dirty_set.count(k)) return;
    const double cx = (k.cx + 0.5) * chunk_m, cy = (k.cy + 0.5) * chunk_m;
    for (const EvictAnchor& a : anchors) {
      const double dx = cx - a.x_m, dy = cy - a.y_m;
      if (dx * dx + dy * dy <= radius_m * radius_m) return;  // near one vehicle: kept
    }
    evict.push_back(k);
  });
  if (evict.empty() || evict.size() < min_evictable) {
    for (const ChunkKey& k : dirty) grid_.markDirty(k);
    return {};
  }
  // WorldGrid cannot erase a chunk: rebuild it from the kept chunks (amortised by
  // min_evictable), then restore the dirty marks the copy overwrote.
  const std::unordered_set<ChunkKey, ChunkKeyHash> evict_set(evict.begin(), evict.end());
  WorldGrid kept(options_.cell_m);
  grid_.forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk& c) {
    if (!evict_set.count(k)) kept.setChunk(k, c.data());
  });
  (void)kept.takeDirty();
  for (const ChunkKey& k : dirty) kept.markDirty(k);
  grid_ = std::move(kept);
  counters_.chunks_evicted += evict.size();
  std::sort(evict.begin(), evict.end());
  // The backend's grid forgets them too, as a host grid does: a later model starts
  // there from unknown. A failure drops the region (reloaded from the host at the next model).
  if (resident_ != nullptr && !resident_region_.empty()) {
    GridPatch zeros;
    for (const ChunkKey& k : evict) {
      const CellBounds c = Intersect(WorldGrid::BoundsOf(k), resident_region_);
      if (c.empty()) continue;
      zeros.reset(c, options_.cell_m);
      if (!resident_->writeCells(zeros)) {
        resident_region_ = CellBounds{};
        ++counters_.resident_batch_failures;
        break;
      }
    }
  }
  return evict;
}

}  // namespace tessera
