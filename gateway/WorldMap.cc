#include "gateway/WorldMap.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>

#include "core/Check.h"
#include "core/Clock.h"
#include "core/IntegerDivision.h"

namespace tessera {

namespace {
constexpr int kChunkCells = WorldGrid::kChunkCells;
constexpr int kCells = ChunkDelta::kCells;
// Chunks whose cells stay within +-2^29: well inside what WaveletMap covers (2^30).
constexpr int64_t kMaxAbsChunk = int64_t{1} << 23;
// Marks a cell observed without changing its value: WaveletMap marks observed the
// cells of a non-zero update, and adding then removing a denormal-free tiny value
// leaves the cell's value as it was (0 + t - t = 0 exactly for an unknown cell).
constexpr float kObserveNudge = 1e-30f;

std::string Hex(uint64_t v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

}  // namespace

Status WorldMapOptions::validate() const {
  if (!(cell_m > 0.0) || !std::isfinite(cell_m)) return MakeError(ErrorKind::kInvalidArgument, "cell_m must be > 0");
  if (!(clamp_log_odds > 0.0f) || !std::isfinite(clamp_log_odds))
    return MakeError(ErrorKind::kInvalidArgument, "clamp_log_odds must be finite and > 0");
  if (change_log_entries == 0) return MakeError(ErrorKind::kInvalidArgument, "change_log_entries must be >= 1");
  if (!(compact_slack_fraction > 0.0 && compact_slack_fraction < 1.0))
    return MakeError(ErrorKind::kInvalidArgument, "compact_slack_fraction must be in (0, 1)");
  if (compact_interval_writes == 0)
    return MakeError(ErrorKind::kInvalidArgument, "compact_interval_writes must be >= 1");
  // The tree inside has bounds of its own on cell_m (it would stop on them).
  return WaveletMapOptions{cell_m}.validate();
}

WorldMap::WorldMap(WorldMapOptions options, SeedMode seed)
    : options_(options),
      map_(WaveletMapOptions{options.cell_m}),
      seeding_(seed == SeedMode::kFromGrid),
      tracking_(seeding_) {
  TESSERA_CHECK(options_.validate().ok());
}

// ---------------------------------------------------------------------------------------
// Writer

Status WorldMap::restore(WaveletMap map, const std::vector<SessionSequence>& sessions, CellBounds bounds,
                         const ChunkRevisions& revisions) {
  if (std::abs(map.cellSize() - options_.cell_m) > 1e-9 * options_.cell_m)
    return MakeError(ErrorKind::kInconsistent, "the saved map's cell size " + std::to_string(map.cellSize()) +
                                                   " m differs from the gateway's " + std::to_string(options_.cell_m));
  if (sessions.size() > kMaxSessions)
    return MakeError(ErrorKind::kInconsistent, std::to_string(sessions.size()) + " sessions, at most " +
                                                   std::to_string(kMaxSessions));
  if (revisions.tracking == RevisionTracking::kOff && (revisions.session_id != 0 || !revisions.revisions.empty()))
    return MakeError(ErrorKind::kInconsistent, "chunk revisions without revision tracking");
  for (const auto& [key, revision] : revisions.revisions)
    if (std::abs(static_cast<int64_t>(key.cx)) > kMaxAbsChunk || std::abs(static_cast<int64_t>(key.cy)) > kMaxAbsChunk)
      return MakeError(ErrorKind::kInconsistent, "a chunk revision beyond +-2^23 chunks");
  // The bounds must hold every observed cell: the observed count inside them (read
  // at the coarsest level that has them in a few blocks) equals the map's.
  const int64_t total = map.observedCount();
  if (bounds.empty() != (total == 0))
    return MakeError(ErrorKind::kInconsistent, "the saved bounds do not match the map's observed cells");
  if (!bounds.empty()) {
    const CellBounds root = map.rootBounds();
    if (bounds.min_x < root.min_x || bounds.min_y < root.min_y || bounds.max_x > root.max_x || bounds.max_y > root.max_y)
      return MakeError(ErrorKind::kInconsistent, "the saved bounds lie outside the map");
    // A cheap consistency check (the CRC already guards against damage): the blocks
    // of the coarsest level that covers `bounds` in at most 64 x 64 blocks must hold
    // all the map's observed cells.
    int level = 0;
    while (((bounds.max_x - 1) >> level) - (bounds.min_x >> level) + 1 > 64 ||
           ((bounds.max_y - 1) >> level) - (bounds.min_y >> level) + 1 > 64)
      ++level;
    const CellBounds blocks{bounds.min_x >> level, bounds.min_y >> level, ((bounds.max_x - 1) >> level) + 1,
                            ((bounds.max_y - 1) >> level) + 1};
    const size_t n = static_cast<size_t>((blocks.max_x - blocks.min_x) * (blocks.max_y - blocks.min_y));
    std::vector<float> v(n), f(n);
    if (auto s = map.readLevel(level, blocks, v.data(), f.data()); !s) return s;
    // Fractions are floats: allow their rounding (2^-23 relative per block).
    const double block_cells = std::ldexp(1.0, 2 * level);
    double inside = 0.0;
    for (float x : f) inside += static_cast<double>(x) * block_cells;
    if (std::abs(inside - static_cast<double>(total)) > 0.5 + 2.4e-7 * block_cells * static_cast<double>(n))
      return MakeError(ErrorKind::kInconsistent, "the saved bounds do not hold every observed cell");
  }
  std::unique_lock lock(mu_);
  map_ = std::move(map);
  bounds_ = bounds;
  // The maxima are derived: rebuilt from the observed chunks (a level-6 block is one
  // chunk; the unobserved ones are skipped by one coarse read).
  maxima_.clear();
  if (!bounds_.empty()) {
    const CellBounds chunks{FloorDiv(bounds_.min_x, kChunkCells), FloorDiv(bounds_.min_y, kChunkCells),
                            CeilDiv(bounds_.max_x, kChunkCells), CeilDiv(bounds_.max_y, kChunkCells)};
    const int64_t cw = chunks.max_x - chunks.min_x;
    std::vector<float> mean(static_cast<size_t>(cw)), frac(static_cast<size_t>(cw));
    for (int64_t cy = chunks.min_y; cy < chunks.max_y; ++cy) {
      TESSERA_CHECK(map_.readLevel(6, {chunks.min_x, cy, chunks.max_x, cy + 1}, mean.data(), frac.data()).ok());
      for (int64_t cx = chunks.min_x; cx < chunks.max_x; ++cx)
        if (frac[static_cast<size_t>(cx - chunks.min_x)] > 0.0f)
          refreshMaximaLocked({static_cast<int32_t>(cx), static_cast<int32_t>(cy)});
    }
  }
  sessions_.clear();
  for (const SessionSequence& s : sessions) sessions_[s.session_id] = {s.last_sequence, ++use_counter_};
  // The file's map is newer knowledge than nothing: deltas follow it, no more seeding.
  // Its seed session's chunk revisions stay in force, as they would in the map saved.
  seeding_ = false;
  tracking_ = revisions.tracking == RevisionTracking::kTracking;
  seed_sessions_.clear();
  if (tracking_ && revisions.session_id != 0) seed_sessions_.push_back(revisions.session_id);
  chunk_state_.clear();
  for (const auto& [key, revision] : revisions.revisions) chunk_state_[key] = ChunkState{revision, true};
  ++version_;
  log_.clear();
  log_floor_ = version_;  // anyone who read before must refetch everything
  return OkStatus();
}

Status WorldMap::validateLocked(const MapUpdate& u) const {
  if (std::abs(u.cell_m - options_.cell_m) > 1e-9 * options_.cell_m)
    return MakeError(ErrorKind::kOutOfRange, "map update: cell_m " + std::to_string(u.cell_m) + " differs from " +
                                                 std::to_string(options_.cell_m));
  if (!std::isfinite(u.clamp_log_odds) || !(u.clamp_log_odds > 0.0f))
    return MakeError(ErrorKind::kInvalidArgument, "map update: clamp_log_odds must be finite and > 0");
  if (u.session_id == 0 || u.sequence == 0)
    return MakeError(ErrorKind::kInvalidArgument, "map update: session_id and sequence must be non-zero");
  const float max_delta = 2.0f * u.clamp_log_odds * (1.0f + 1e-6f);
  for (const ChunkDelta& d : u.chunks) {
    if (std::abs(static_cast<int64_t>(d.key.cx)) > kMaxAbsChunk || std::abs(static_cast<int64_t>(d.key.cy)) > kMaxAbsChunk)
      return MakeError(ErrorKind::kOutOfRange, "map update: chunk key beyond +-2^23");
    if (d.delta.size() != static_cast<size_t>(kCells))
      return MakeError(ErrorKind::kInconsistent, "map update: a chunk has " + std::to_string(d.delta.size()) +
                                                     " deltas, not 4096");
    for (float v : d.delta)
      if (!std::isfinite(v) || std::abs(v) > max_delta)
        return MakeError(ErrorKind::kOutOfRange, "map update: a delta is non-finite or beyond 2 * clamp");
  }
  return OkStatus();
}

Expected<ApplyOutcome> WorldMap::apply(const MapUpdate& u) {
  std::unique_lock lock(mu_);
  if (auto s = validateLocked(u); !s) {
    ++counters_.rejected;
    last_error_ = s.error().ToString();
    return s.error();
  }
  auto it = sessions_.find(u.session_id);
  const bool known = it != sessions_.end();
  if (known && u.sequence <= it->second.last_sequence) {
    ++counters_.duplicates;
    return ApplyOutcome::kDuplicate;
  }
  ApplyOutcome outcome = ApplyOutcome::kApplied;
  if (known && u.sequence > it->second.last_sequence + 1) {
    ++counters_.gaps;
    counters_.lost += u.sequence - it->second.last_sequence - 1;
    last_error_ = "map update: session " + Hex(u.session_id) + " skipped from sequence " +
                  std::to_string(it->second.last_sequence) + " to " + std::to_string(u.sequence) + " (" +
                  std::to_string(u.sequence - it->second.last_sequence - 1) + " samples lost)";
    outcome = ApplyOutcome::kAppliedAfterGap;
  }
  if (!known && u.sequence > 1) ++counters_.late_joins;  // the history did not reach its start
  if (tracking_) {
    if (seed_sessions_.empty()) {
      seed_sessions_.push_back(u.session_id);
    } else if (std::find(seed_sessions_.begin(), seed_sessions_.end(), u.session_id) == seed_sessions_.end()) {
      if (isShardPeerLocked(u.session_id)) seed_sessions_.push_back(u.session_id);
      else endSeedingLocked();
    }
  }
  ++version_;
  for (const ChunkDelta& d : u.chunks) {
    if (tracking_) {
      ChunkState& cs = chunk_state_[d.key];
      if (d.revision <= cs.revision) {  // already in the map through a seeded chunk
        ++counters_.chunks_skipped;
        continue;
      }
      // A delta from unknown onto a chunk the map holds: fusion evicted the chunk and
      // sees it again. The delta carries all fusion knows of it now, so the map, adding
      // it, holds that and what fusion forgot: more than any absolute chunk of it.
      if (d.previous_revision == 0 && cs.revision != 0) cs.forgotten_by_fusion = true;
      cs.exact = d.previous_revision == 0 || (cs.exact && d.previous_revision == cs.revision);
      cs.revision = d.revision;
    }
    // Validated above: fusePatch cannot fail on a chunk within +-2^23.
    TESSERA_CHECK(applyChunkLocked(d).ok());
    ++counters_.chunks_applied;
  }
  if (!known) {
    if (sessions_.size() >= kMaxSessions) {  // forget the least recently seen session
      auto oldest = std::min_element(sessions_.begin(), sessions_.end(),
                                     [](const auto& a, const auto& b) { return a.second.last_seen < b.second.last_seen; });
      sessions_.erase(oldest);
    }
    it = sessions_.emplace(u.session_id, Session{}).first;
  }
  it->second.last_sequence = u.sequence;
  it->second.last_seen = ++use_counter_;
  ++counters_.applied;
  last_update_ns_ = WallClockNs();
  maybeCompactLocked();
  return outcome;
}

void WorldMap::maybeCompactLocked() {
  if (++writes_since_compaction_check_ < options_.compact_interval_writes) return;
  writes_since_compaction_check_ = 0;
  const size_t held = map_.bytesUsed(), needed = map_.compactedBytes();
  if (static_cast<double>(held - needed) <= options_.compact_slack_fraction * static_cast<double>(held)) return;
  const int64_t t0 = MonotonicClockNs();
  map_.compact();
  const double ms = static_cast<double>(MonotonicClockNs() - t0) * 1e-6;
  ++counters_.compactions;
  counters_.compaction_ms_total += ms;
  counters_.compaction_ms_last = ms;
  counters_.compaction_bytes_freed += held - map_.bytesUsed();
}

Status WorldMap::applyChunkLocked(const ChunkDelta& d) {
  const CellBounds cells = d.cells();
  bool any = false;
  CellBounds touched;  // cells with a change, for bounds_
  for (int y = 0; y < kChunkCells; ++y)
    for (int x = 0; x < kChunkCells; ++x)
      if (d.delta[static_cast<size_t>(y * kChunkCells + x)] != 0.0f || d.newlyObserved(x, y)) {
        const CellBounds c{cells.min_x + x, cells.min_y + y, cells.min_x + x + 1, cells.min_y + y + 1};
        touched = Union(touched, c);
        any = true;
      }
  if (!any) return OkStatus();
  if (auto s = map_.fusePatch(cells, d.delta.data(), options_.clamp_log_odds); !s) return s;
  markObservedLocked(d);
  refreshMaximaLocked(d.key);
  growBoundsLocked(touched);
  recordChangeLocked(cells);
  return OkStatus();
}

void WorldMap::refreshMaximaLocked(ChunkKey key) {
  const CellBounds cells{int64_t{key.cx} * kChunkCells, int64_t{key.cy} * kChunkCells,
                         (int64_t{key.cx} + 1) * kChunkCells, (int64_t{key.cy} + 1) * kChunkCells};
  std::array<float, kCells> v, f;
  TESSERA_CHECK(map_.readLevel(0, cells, v.data(), f.data()).ok());
  for (int i = 0; i < kCells; ++i)
    if (f[static_cast<size_t>(i)] == 0.0f) v[static_cast<size_t>(i)] = std::numeric_limits<float>::quiet_NaN();
  maxima_.setChunk(key, v.data());
}

Status WorldMap::readMaximaLocked(int level, const CellBounds& blocks, float* out) const {
  if (level >= BlockMaxPyramid::kFirstLevel) return maxima_.read(level, blocks, out);
  // Level 1: from the cells, a strip of block rows at a time.
  const int64_t w = blocks.max_x - blocks.min_x;
  constexpr int64_t kStripRows = 64;
  std::vector<float> v, f;
  for (int64_t y0 = blocks.min_y; y0 < blocks.max_y; y0 += kStripRows) {
    const int64_t y1 = std::min(blocks.max_y, y0 + kStripRows);
    const CellBounds cells{2 * blocks.min_x, 2 * y0, 2 * blocks.max_x, 2 * y1};
    const size_t n = static_cast<size_t>((cells.max_x - cells.min_x) * (cells.max_y - cells.min_y));
    v.resize(n), f.resize(n);
    if (auto s = map_.readLevel(0, cells, v.data(), f.data()); !s) return s;
    const int64_t cw = 2 * w;
    for (int64_t by = y0; by < y1; ++by)
      for (int64_t bx = 0; bx < w; ++bx) {
        float m = std::numeric_limits<float>::quiet_NaN();
        for (int64_t dy = 0; dy < 2; ++dy)
          for (int64_t dx = 0; dx < 2; ++dx) {
            const size_t i = static_cast<size_t>((2 * (by - y0) + dy) * cw + 2 * bx + dx);
            if (f[i] > 0.0f) m = std::fmax(m, v[i]);
          }
        out[(by - blocks.min_y) * w + bx] = m;
      }
  }
  return OkStatus();
}

void WorldMap::markObservedLocked(const ChunkDelta& d) {
  const CellBounds cells = d.cells();
  for (int y = 0; y < kChunkCells; ++y) {
    if (d.newly_observed[static_cast<size_t>(y)] == 0) continue;
    for (int x = 0; x < kChunkCells; ++x) {
      if (!d.newlyObserved(x, y) || d.delta[static_cast<size_t>(y * kChunkCells + x)] != 0.0f) continue;
      const int64_t ix = cells.min_x + x, iy = cells.min_y + y;
      if (map_.observed(ix, iy)) continue;
      (void)map_.addDelta(ix, iy, kObserveNudge);
      (void)map_.addDelta(ix, iy, -kObserveNudge);
    }
  }
}

bool WorldMap::seedChunk(ChunkKey key, uint64_t revision, const float* values) {
  std::unique_lock lock(mu_);
  if (!seeding_ || std::abs(static_cast<int64_t>(key.cx)) > kMaxAbsChunk ||
      std::abs(static_cast<int64_t>(key.cy)) > kMaxAbsChunk) {
    ++counters_.seed_ignored;
    return false;
  }
  // An equal revision is applied when the chunk's deltas did not chain from unknown
  // (the history began after its first publication): the absolute values are the
  // state after that delta, which the map then holds only partly.
  ChunkState& cs = chunk_state_[key];
  if (cs.forgotten_by_fusion || revision < cs.revision || (revision == cs.revision && cs.exact)) {
    ++counters_.seed_ignored;
    return false;
  }
  ChunkDelta d;
  d.key = key;
  d.revision = revision;
  d.delta.assign(kCells, 0.0f);
  std::vector<float> now(kCells), frac(kCells);
  const CellBounds cells = d.cells();
  TESSERA_CHECK(map_.readLevel(0, cells, now.data(), frac.data()).ok());
  // Fusion's cells never turn unknown but by eviction: an absolute chunk unknown where
  // the map has observed is one fusion evicted and sees again, come before its delta
  // from unknown (another topic). That delta is what the map adds; this is ignored.
  for (int i = 0; i < kCells; ++i)
    if (std::isnan(values[i]) && frac[static_cast<size_t>(i)] > 0.0f) {
      cs.forgotten_by_fusion = true;
      ++counters_.seed_ignored;
      return false;
    }
  cs.revision = revision;
  cs.exact = true;
  for (int i = 0; i < kCells; ++i) {
    const float v = values[i];
    if (std::isnan(v)) continue;
    // Fusion's value is clamped; a stray one beyond the gateway's clamp is held to it.
    const float target = std::clamp(v, -options_.clamp_log_odds, options_.clamp_log_odds);
    d.delta[static_cast<size_t>(i)] = target - now[static_cast<size_t>(i)];
    if (frac[static_cast<size_t>(i)] == 0.0f)
      d.newly_observed[static_cast<size_t>(i / kChunkCells)] |= uint64_t{1} << (i % kChunkCells);
  }
  ++version_;
  TESSERA_CHECK(applyChunkLocked(d).ok());
  ++counters_.seeded;
  last_update_ns_ = WallClockNs();
  maybeCompactLocked();
  return true;
}

void WorldMap::endSeedingLocked() {
  seeding_ = false;
  tracking_ = false;
  seed_sessions_.clear();
  chunk_state_.clear();
}

bool WorldMap::isShardPeerLocked(uint64_t session_id) const {
  auto shard = [&](uint64_t id) -> const ShardOfSession* {
    auto it = shard_of_session_.find(id);
    return it == shard_of_session_.end() ? nullptr : &it->second;
  };
  const ShardOfSession* s = shard(session_id);
  if (s == nullptr || s->count < 2) return false;
  for (uint64_t seed : seed_sessions_) {
    const ShardOfSession* t = shard(seed);
    if (t == nullptr || t->count != s->count || t->index == s->index) return false;
  }
  return true;
}

bool WorldMap::awaitsShardStatus(uint64_t session_id) const {
  std::shared_lock lock(mu_);
  if (!tracking_ || seed_sessions_.empty() ||
      std::find(seed_sessions_.begin(), seed_sessions_.end(), session_id) != seed_sessions_.end())
    return false;
  if (!shard_of_session_.count(session_id)) return true;
  for (uint64_t seed : seed_sessions_)
    if (!shard_of_session_.count(seed)) return true;
  return false;
}

void WorldMap::noteShardSession(uint64_t session_id, int shard_index, int shard_count) {
  std::unique_lock lock(mu_);
  auto it = shard_of_session_.find(session_id);
  if (it == shard_of_session_.end()) {
    if (shard_of_session_.size() >= kMaxSessions) {  // forget the least recently noted
      auto oldest = std::min_element(shard_of_session_.begin(), shard_of_session_.end(),
                                     [](const auto& a, const auto& b) { return a.second.last_seen < b.second.last_seen; });
      shard_of_session_.erase(oldest);
    }
    it = shard_of_session_.emplace(session_id, ShardOfSession{}).first;
  }
  it->second.index = shard_index;
  it->second.count = shard_count;
  it->second.last_seen = ++use_counter_;
  // A new session that is no concurrent shard of the seeding ones is a restart: seeding
  // ends now, not at its first delta, so that its absolute chunks (which know less than
  // the map) are not taken in between and then added to by that delta.
  if (tracking_ && !seed_sessions_.empty() &&
      std::find(seed_sessions_.begin(), seed_sessions_.end(), session_id) == seed_sessions_.end()) {
    bool seeds_known = true;
    for (uint64_t seed : seed_sessions_) seeds_known = seeds_known && shard_of_session_.count(seed) > 0;
    if (seeds_known && !isShardPeerLocked(session_id)) endSeedingLocked();
  }
}

void WorldMap::reject(const std::string& error) {
  std::unique_lock lock(mu_);
  ++counters_.rejected;
  last_error_ = error;
}

void WorldMap::setFusionStatus(nlohmann::json fusion_status) {
  std::unique_lock lock(mu_);
  fusion_status_ = std::move(fusion_status);
}

void WorldMap::recordChangeLocked(const CellBounds& cells) {
  log_.emplace_back(version_, cells);
  while (log_.size() > options_.change_log_entries) {
    log_floor_ = std::max(log_floor_, log_.front().first);
    log_.pop_front();
  }
}

void WorldMap::growBoundsLocked(const CellBounds& cells) { bounds_ = Union(bounds_, cells); }

// ---------------------------------------------------------------------------------------
// Persistence bookkeeping

WorldMapSnapshot WorldMap::snapshot() const {
  std::shared_lock lock(mu_);
  WorldMapSnapshot s;
  s.wavelet = map_.serialize();
  s.bounds = bounds_;
  s.version = version_;
  for (const auto& [id, sess] : sessions_) s.sessions.push_back({id, sess.last_sequence});
  std::sort(s.sessions.begin(), s.sessions.end(),
            [](const SessionSequence& a, const SessionSequence& b) { return a.session_id < b.session_id; });
  if (tracking_) {
    s.chunk_revisions.tracking = RevisionTracking::kTracking;
    s.chunk_revisions.session_id = seed_sessions_.empty() ? 0 : seed_sessions_.front();
    s.chunk_revisions.revisions.reserve(chunk_state_.size());
    for (const auto& [key, cs] : chunk_state_) s.chunk_revisions.revisions.emplace_back(key, cs.revision);
    std::sort(s.chunk_revisions.revisions.begin(), s.chunk_revisions.revisions.end());
  }
  return s;
}

void WorldMap::recordSave(SaveRecord record) {
  std::unique_lock lock(mu_);
  last_save_ = std::move(record);
}

void WorldMap::recordLoad(nlohmann::json load_report) {
  std::unique_lock lock(mu_);
  load_report_ = std::move(load_report);
}

// ---------------------------------------------------------------------------------------
// Reads

CellBounds WorldMap::bounds() const {
  std::shared_lock lock(mu_);
  return bounds_;
}

Status WorldMap::readLevel(int level, const CellBounds& blocks, BlockReduction reduction, float* out) const {
  if (level < 0 || level > 40) return MakeError(ErrorKind::kInvalidArgument, "level must be in [0, 40]");
  if (blocks.empty()) return MakeError(ErrorKind::kInvalidArgument, "region is empty");
  const int64_t w = blocks.max_x - blocks.min_x, h = blocks.max_y - blocks.min_y;
  if (w > (int64_t{1} << 16) || h > (int64_t{1} << 16))
    return MakeError(ErrorKind::kOutOfRange, "region is too large (at most 65536 blocks a side)");
  const size_t n = static_cast<size_t>(w * h);
  std::vector<float> frac(n), maxima;
  const bool walls = reduction == BlockReduction::kMax && level > 0;
  {
    std::shared_lock lock(mu_);
    if (auto s = map_.readLevel(level, blocks, out, frac.data()); !s) return s;
    if (walls) {
      maxima.resize(n);
      if (auto s = readMaximaLocked(level, blocks, maxima.data()); !s) return s;
    }
  }
  // WaveletMap's block mean counts unobserved cells as 0: the mean over the observed
  // ones is mean / fraction observed.
  for (size_t i = 0; i < n; ++i) out[i] = frac[i] > 0.0f ? out[i] / frac[i] : std::numeric_limits<float>::quiet_NaN();
  if (walls)
    for (size_t i = 0; i < n; ++i)
      if (maxima[i] >= kWallLogOdds) out[i] = maxima[i];
  return OkStatus();
}

uint64_t WorldMap::version() const {
  std::shared_lock lock(mu_);
  return version_;
}

MapChanges WorldMap::changesSince(uint64_t v) const {
  std::shared_lock lock(mu_);
  MapChanges c;
  c.version = version_;
  if (v >= version_) return c;
  if (v < log_floor_) {
    c.everything = true;
    return c;
  }
  for (auto it = log_.rbegin(); it != log_.rend() && it->first > v; ++it) c.regions.push_back(it->second);
  return c;
}

float WorldMap::cell(int64_t ix, int64_t iy) const {
  std::shared_lock lock(mu_);
  return map_.cell(ix, iy);
}

bool WorldMap::observed(int64_t ix, int64_t iy) const {
  std::shared_lock lock(mu_);
  return map_.observed(ix, iy);
}

std::vector<SessionSequence> WorldMap::sessions() const { return snapshot().sessions; }

bool WorldMap::seeding() const {
  std::shared_lock lock(mu_);
  return seeding_;
}

size_t WorldMap::bytesUsed() const {
  std::shared_lock lock(mu_);
  return map_.bytesUsed();
}

size_t WorldMap::nodeCount() const {
  std::shared_lock lock(mu_);
  return map_.nodeCount();
}

nlohmann::json WorldMap::status() const {
  std::shared_lock lock(mu_);
  nlohmann::json j = fusion_status_.is_object() ? fusion_status_ : nlohmann::json::object();
  nlohmann::json sessions = nlohmann::json::array();
  for (const auto& [id, s] : sessions_) sessions.push_back({{"session_id", Hex(id)}, {"last_sequence", s.last_sequence}});
  nlohmann::json save = nullptr;
  if (last_save_)
    save = {{"unix_ns", last_save_->unix_ns}, {"ok", last_save_->ok},       {"error", last_save_->error},
            {"version", last_save_->version}, {"bytes", last_save_->bytes},
            {"duration_ms", last_save_->duration_ms}};
  // Joins the server's "map" object (gateway/http/StatusEndpoint.h), whose version
  // and bounds stand: one block for what the map holds and what became of its inputs.
  j["map"] = {{"version", version_},
              {"known_cells", map_.observedCount()},
              {"bytes_used", map_.bytesUsed()},
              {"nodes", map_.nodeCount()},
              {"compactions", counters_.compactions},
              {"compaction_ms_total", counters_.compaction_ms_total},
              {"compaction_ms_last", counters_.compaction_ms_last},
              {"compaction_bytes_freed", counters_.compaction_bytes_freed},
              {"updates_applied", counters_.applied},
              {"duplicates", counters_.duplicates},
              {"sequence_gaps", counters_.gaps},
              {"updates_lost", counters_.lost},
              {"late_joins", counters_.late_joins},
              {"updates_rejected", counters_.rejected},
              {"chunks_applied", counters_.chunks_applied},
              {"chunks_skipped_as_seeded", counters_.chunks_skipped},
              {"grid_chunks_seeded", counters_.seeded},
              {"grid_chunks_ignored", counters_.seed_ignored},
              {"seeding", seeding_},
              {"revision_tracking", tracking_},
              {"last_error", last_error_},
              {"last_update_ns", last_update_ns_},
              {"sessions", sessions},
              {"clamp_log_odds", options_.clamp_log_odds},
              {"last_save", save},
              {"load", load_report_}};
  return j;
}

}  // namespace tessera
