#pragma once
// The gateway's world map: a WaveletMap (wavelet/WaveletMap.h) fed by fusion's
// tessera/map_update deltas (core/MapUpdate.h), served through MapSource.
// docs/persistence.md describes how it is kept, saved and restored.
//
// Applying. Each chunk's deltas go in with WaveletMap::fusePatch, i.e. new =
// clamp(old + delta) per changed cell, clamp +-7 by default (fusion's). Why
// fusePatch rather than the linear addPatch: while the gateway follows fusion
// sample by sample the clamp never bites (fusion's values are already clamped, so
// old + delta is within the bound up to rounding), but whenever the gateway's value
// differs from what fusion's delta was computed against (a map restored from a save
// older than fusion's history, a chunk that fusion evicted and saw again, a fusion
// restarted over a known area) the linear sum could leave [-clamp, clamp] and drift
// without bound; the clamp keeps the map a clamped log-odds map, as fusion's is, and
// lets fusePatch snap saturated cells onto the bound so those blocks prune.
// Cells flagged newly observed with a zero delta are marked observed too.
//
// Sequencing. Per fusion session (a random id per fusion process), the last applied
// sequence number: a sample at or below it is a duplicate (counted, skipped: e.g.
// the transient-local history re-delivered to a gateway restarted from its file); a
// jump is a gap (counted with the number of samples lost, then applied); a new
// session starts its own sequence. Sessions are kept for the kMaxSessions most
// recently seen.
//
// Seeding (a gateway with no saved map). tessera/map_update's history covers minutes,
// not a whole run, so a gateway that starts late with an empty map and no file also
// reads tessera/grid's transient-local chunks (absolute values) through seedChunk():
// each sets the chunk to fusion's values (delta = value - current). Both topics carry
// the same per-chunk grid revision, so a delta whose revision is not newer than what
// a chunk was seeded or updated with is already in the map and is skipped. A delta
// also names the revision it starts from: a chunk whose deltas chain from unknown
// (or from a seed) holds fusion's values exactly, and an absolute chunk of the same
// revision is then skipped; one whose chain is broken (the history began after the
// chunk's first publication) takes the absolute chunk of that revision or newer. An
// absolute chunk older than the chunk's last delta is ignored. A chunk fusion evicted
// and sees again comes from unknown (previous revision 0) while the map holds it: its
// deltas add onto what the map held, for every cell alike (clamped), since the world
// map keeps all evidence ever fused and fusion's window forgets; fusion's absolute
// values of it know less than the map and are ignored from then on (also when one
// comes before the delta: it is unknown where the map has observed). Seeding
// belongs to the first fusion session seen and ends when another session appears (a
// restarted fusion's absolute chunks know less than the world map), unless the new
// session is a concurrent shard of the seeding ones (fusion split by region,
// fusion/ShardPartition.h): shard I of N, as noteShardSession() says, beside seeding
// shards of the same N and other indices. Shards own disjoint chunks, so per chunk
// there is still one fusion whose deltas and absolute values chain; seeding goes on
// for all of them. DDS keeps no order between a shard's status and its deltas: a
// delta that comes before any status naming its session (awaitsShardStatus) waits in
// MapFeed for that status, at most MapFeedOptions::shard_status_wait_s; with none by
// then it ends seeding, as a restart does. The status of a session that is no
// concurrent shard of the seeding ones (a restart) ends seeding when it comes, before
// that session's first absolute chunk can be taken.
//
// Compaction. Pruning frees node slots the pools keep for reuse, and the pools grow
// by doubling: what the tree holds can be twice what its nodes cost. The writer
// repacks the tree (WaveletMap::compact, under the write lock it holds to apply) when
// the slack is more than compact_slack_fraction of the bytes held, looking every
// compact_interval_writes writes; values and observed flags are unchanged, the map's
// version too. status() counts the compactions and their time.
//
// Threads: one writer (the DDS loop: apply, seedChunk, reject, setFusionStatus),
// many readers (the HTTP workers, the saver thread): a std::shared_mutex.
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <shared_mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/MapUpdate.h"
#include "gateway/BlockMaxPyramid.h"
#include "gateway/MapSource.h"
#include "wavelet/WaveletMap.h"

namespace tessera {

struct WorldMapOptions {
  double cell_m = 0.05;         // metres per world cell; must equal fusion's
  float clamp_log_odds = 7.0f;  // |L| bound kept by apply() (fusion's default clamp)
  size_t change_log_entries = 4096;  // changed-chunk rectangles kept for changesSince
  // Compaction (WaveletMap::compact). The tree's pools keep freed slots and growth
  // reserve; the writer repacks them when that slack exceeds this fraction of the
  // bytes held, in (0, 1) ...
  double compact_slack_fraction = 0.25;
  // ... looking at most once per this many writes (applied samples and seeded chunks),
  // so that the write lock is never taken for a repack per delta.
  uint64_t compact_interval_writes = 256;
  Status validate() const;
};

enum class SeedMode {
  kFromGrid,  // accept seedChunk() (an empty map with no saved file)
  kNone,      // ignore it (the map came from a file, or a test wants deltas only)
};

enum class ApplyOutcome {
  kApplied,
  kAppliedAfterGap,  // applied, but samples of its session were lost before it
  kDuplicate,        // already applied (or older): skipped
  kHeld,             // MapFeed: held back until its session's status (applied later)
};

struct SessionSequence {
  uint64_t session_id = 0;
  uint64_t last_sequence = 0;
};

// The per-chunk revisions a seeding map tracks (see Seeding above), as saved with it.
// A chunk seeded from tessera/grid at revision r holds fusion's values of a delta
// that may not have arrived yet: the map is then ahead of its session's last applied
// sequence for that chunk. A map restored from a save keeps skipping the session's
// deltas at or below each chunk's revision, as the live map would; without this, a
// gateway restarted from its file applied those deltas a second time.
enum class RevisionTracking {
  kOff,       // the map never seeded, or seeding ended (another session appeared)
  kTracking,  // deltas of `session_id` (0: the first session seen) are checked per chunk
};
struct ChunkRevisions {
  RevisionTracking tracking = RevisionTracking::kOff;
  uint64_t session_id = 0;
  std::vector<std::pair<ChunkKey, uint64_t>> revisions;  // sorted by (cy, cx); empty when kOff
};

// What the saver writes: the map's bytes and the bookkeeping that goes with them.
struct WorldMapSnapshot {
  std::vector<uint8_t> wavelet;  // WaveletMap::serialize()
  std::vector<SessionSequence> sessions;
  ChunkRevisions chunk_revisions;
  CellBounds bounds;
  uint64_t version = 0;
};

struct SaveRecord {
  int64_t unix_ns = 0;  // when it finished
  bool ok = false;
  std::string error;
  uint64_t version = 0;  // the map version it holds
  size_t bytes = 0;
  double duration_ms = 0.0;  // snapshot + encode + write + fsyncs + rename
};

class WorldMap final : public MapSource {
 public:
  static constexpr size_t kMaxSessions = 64;

  // TESSERA_CHECKs options.validate() (the command validates first).
  explicit WorldMap(WorldMapOptions options, SeedMode seed = SeedMode::kNone);

  // --- The writer (DDS loop) ----------------------------------------------------------
  // Replaces the map with a loaded one (at start, before any update). It does not
  // seed from tessera/grid again; a map saved while seeding goes on skipping its seed
  // session's deltas per chunk revision (ChunkRevisions). Errors (kInconsistent): a
  // cell size other than the options', bounds that do not match the map's observed
  // cells, more than kMaxSessions sessions, revisions without tracking or of chunks
  // beyond +-2^23. The map is unchanged then.
  Status restore(WaveletMap map, const std::vector<SessionSequence>& sessions, CellBounds bounds,
                 const ChunkRevisions& revisions);
  // Applies one sample. Errors (the whole sample rejected, the map unchanged, counted
  // in status()): a cell size other than the map's, a chunk outside the map's reach,
  // a wrong delta count, a non-finite delta or |delta| > 2 * the sample's clamp.
  Expected<ApplyOutcome> apply(const MapUpdate& update);
  // tessera/grid's absolute chunk (kCells values, NaN = unknown) while seeding; false
  // (and counted) when it was ignored: not seeding, or older than the chunk's last delta.
  bool seedChunk(ChunkKey key, uint64_t revision, const float* values);
  // A sample that failed before apply (undecodable on the wire): counted as rejected.
  void reject(const std::string& error);
  // Fusion's status as the gateway reports it (top-level keys merged into status()).
  void setFusionStatus(nlohmann::json fusion_status);
  // That fusion session `session_id` fuses shard `shard_index` of `shard_count` (its
  // tessera/fusion_status; a count of 1: unsharded), for Seeding above. The newest
  // kMaxSessions sessions are kept.
  void noteShardSession(uint64_t session_id, int shard_index, int shard_count);

  // --- Persistence bookkeeping (the saver thread) ---------------------------------------
  WorldMapSnapshot snapshot() const;  // under the read lock
  void recordSave(SaveRecord record);
  void recordLoad(nlohmann::json load_report);  // what happened to the file at start

  // --- MapSource -----------------------------------------------------------------------
  double cellSize() const override { return options_.cell_m; }
  CellBounds bounds() const override;
  using MapSource::readLevel;
  Status readLevel(int level, const CellBounds& blocks, BlockReduction reduction, float* out) const override;
  uint64_t version() const override;
  MapChanges changesSince(uint64_t version) const override;
  nlohmann::json status() const override;

  // --- Reads for tests and tools --------------------------------------------------------
  float cell(int64_t ix, int64_t iy) const;
  bool observed(int64_t ix, int64_t iy) const;
  std::vector<SessionSequence> sessions() const;
  bool seeding() const;
  // Whether a delta of `session_id` would end seeding only because no status has yet
  // said whether it, or a seeding session, is a shard (noteShardSession): DDS keeps
  // no order between tessera/fusion_status and tessera/map_update, so a shard's
  // first delta can come before the status naming it. MapFeed holds such deltas
  // back for a while instead of ending seeding at once.
  bool awaitsShardStatus(uint64_t session_id) const;
  // The tree's heap bytes (WaveletMap::bytesUsed: pools with the slack left since the
  // last compaction) and live nodes, as status() reports them.
  size_t bytesUsed() const;
  size_t nodeCount() const;

 private:
  struct Counters {
    uint64_t applied = 0, duplicates = 0, gaps = 0, lost = 0, late_joins = 0, rejected = 0;
    uint64_t chunks_applied = 0, chunks_skipped = 0, seeded = 0, seed_ignored = 0;
    uint64_t compactions = 0;
    double compaction_ms_total = 0.0, compaction_ms_last = 0.0;
    size_t compaction_bytes_freed = 0;  // over all compactions
  };
  struct Session {
    uint64_t last_sequence = 0;
    uint64_t last_seen = 0;  // order of last use, for eviction
  };
  Status applyChunkLocked(const ChunkDelta& d);
  // The chunk's cells (NaN: not observed) into maxima_.
  void refreshMaximaLocked(ChunkKey key);
  // BlockReduction::kMax's maxima of `blocks` at `level` >= 1 (NaN: none observed).
  Status readMaximaLocked(int level, const CellBounds& blocks, float* out) const;
  void markObservedLocked(const ChunkDelta& d);
  void recordChangeLocked(const CellBounds& cells);
  void growBoundsLocked(const CellBounds& cells);
  void endSeedingLocked();
  // Whether `session_id` is a concurrent shard of every seeding session (Seeding above).
  bool isShardPeerLocked(uint64_t session_id) const;
  // One write done: every compact_interval_writes of them, compacts if the slack is worth it.
  void maybeCompactLocked();
  Status validateLocked(const MapUpdate& u) const;

  const WorldMapOptions options_;
  mutable std::shared_mutex mu_;
  WaveletMap map_;
  BlockMaxPyramid maxima_;  // beside the tree: what the means lose (BlockReduction::kMax)
  CellBounds bounds_;  // observed cells' bounding box (never shrinks)
  uint64_t version_ = 0;
  uint64_t log_floor_ = 0;  // changesSince(v) for v < this: everything
  std::deque<std::pair<uint64_t, CellBounds>> log_;
  std::unordered_map<uint64_t, Session> sessions_;
  uint64_t use_counter_ = 0;
  bool seeding_ = false;   // seedChunk() takes tessera/grid chunks
  bool tracking_ = false;  // deltas are checked against chunk_state_ (seeding, or restored so)
  // The sessions whose deltas and absolute chunks seed the map: the first seen, and
  // the concurrent shards beside it (saved: the first). Empty: none seen yet.
  std::vector<uint64_t> seed_sessions_;
  struct ShardOfSession {
    int index = 0, count = 1;
    uint64_t last_seen = 0;  // order of last note, for eviction
  };
  std::unordered_map<uint64_t, ShardOfSession> shard_of_session_;
  struct ChunkState {
    uint64_t revision = 0;  // of the last delta or absolute chunk applied
    bool exact = true;      // holds all fusion's evidence up to that revision (chain unbroken)
    // Fusion evicted the chunk and published it again from unknown: the map adds its
    // new evidence onto the old, and fusion's absolute values (which lack the old) are
    // ignored from then on.
    bool forgotten_by_fusion = false;
  };
  std::unordered_map<ChunkKey, ChunkState, ChunkKeyHash> chunk_state_;  // while tracking_
  Counters counters_;
  uint64_t writes_since_compaction_check_ = 0;
  std::string last_error_;
  nlohmann::json fusion_status_ = nlohmann::json::object();
  std::optional<SaveRecord> last_save_;
  nlohmann::json load_report_;
  int64_t last_update_ns_ = 0;
};

}  // namespace tessera
