#pragma once
// What the gateway does with each sample it takes from DDS: tessera/map_update
// deltas and (while seeding an empty map) tessera/grid chunks are decoded, checked
// and applied to the WorldMap; tessera/fusion_status is shown in /api/status (one
// status per fusion process: several when fusion is split by region, each shard
// with its own fusion_id and session, whose disjoint chunks' deltas all go into the
// one map). A
// sample that fails is rejected whole, before anything of it reaches the map, and
// counted (here, and in the map's own status); the error is returned so the command
// can log it. Kept out of app/GatewayCommand.cc so the bad-input matrix
// (docs/reliability.md) runs the gateway's own path without DDS: the samples come in
// as the generated types, the DataReaders stay in the command.
#include <cstdint>
#include <deque>
#include <map>
#include <string>

#include "GridPubSubTypes.h"
#include "MapUpdatePubSubTypes.h"
#include "StatusPubSubTypes.h"
#include "core/Clock.h"
#include "core/Expected.h"
#include "dds/MapUpdateCodec.h"
#include "gateway/WorldMap.h"

namespace tessera {

struct MapFeedOptions {
  double cell_m = 0.05;             // the world map's; samples with another cell size are rejected
  float max_abs_log_odds = 100.0f;  // tessera/grid values beyond this are rejected
  // A fusion whose last tessera/fusion_status is older than this is not live (s; fusion
  // sends one a second, so three missed in a row).
  double fusion_live_s = 3.0;
  // A delta whose session the map cannot yet tell a concurrent shard from a restart
  // (WorldMap::awaitsShardStatus) waits at most this long for the status naming it,
  // then is applied as it is (s; statuses come at least once a second).
  double shard_status_wait_s = 2.0;
  Status validate() const;
};

struct MapFeedCounters {
  uint64_t map_updates_received = 0, map_updates_rejected = 0;
  uint64_t grid_chunks_received = 0, grid_chunks_rejected = 0;  // rejected: undecodable or invalid
  uint64_t fusion_status_received = 0, fusion_status_malformed = 0;
  uint64_t map_updates_held = 0;  // waited for their session's status (MapFeedOptions::shard_status_wait_s)
};

// Which topic a payload that could not be deserialized came from.
enum class FeedTopic { kMapUpdate, kGrid, kFusionStatus };

class MapFeed {
 public:
  // TESSERA_CHECKs options.validate() (the command validates first). `map` must
  // outlive the feed.
  MapFeed(WorldMap& map, MapFeedOptions options);

  // One tessera/map_update sample, received at `received_mono_ns`: decoded
  // (dds/MapUpdateCodec.h), then applied (WorldMap::apply: duplicates skipped, gaps
  // counted), or held back, in order with its session's later ones, while the map
  // awaits the status that says whether its session is a shard (kHeld; applied by
  // the status that names it, or by publishStatus once shard_status_wait_s passed,
  // or when kMaxHeld are held). The error is the rejection.
  Expected<ApplyOutcome> onMapUpdate(const msg::MapUpdate& sample, int64_t received_mono_ns = MonotonicClockNs());
  // One tessera/grid chunk: decoded (dds/GridCodec.h), then offered to the map's
  // seeding; false when the map ignored it (not seeding, or older than its deltas).
  Expected<bool> onGridChunk(const msg::GridChunk& sample);
  // One tessera/fusion_status, received at `received_mono_ns` (the gateway's monotonic
  // clock). The newest of each fusion_id is kept (the kMaxFusions heard from last),
  // and its session's shard is told to the map (WorldMap::noteShardSession).
  void onFusionStatus(const msg::FusionStatus& sample, int64_t received_mono_ns = MonotonicClockNs());
  // A payload the generated type could not deserialize (TakeResult::kMalformed).
  Error onMalformed(FeedTopic topic);
  // Hands fusion's status and these counters to the map's status (/api/status), as
  // of `now_mono_ns`: the top-level keys are one fusion's (the live one of the lowest
  // shard index, the newest heard among equals; none live: the newest heard), so that
  // the counters /metrics makes of them stay one fusion's from status to status;
  // "fusion_shards" lists every fusion heard; map_caught_up holds for every live one.
  void publishStatus(int64_t now_mono_ns = MonotonicClockNs());
  // Applies every held delta (the gateway stopping: none is lost).
  void releaseAllHeld(int64_t now_mono_ns = MonotonicClockNs());

  static constexpr size_t kMaxFusions = 64;
  static constexpr size_t kMaxHeld = 256;  // deltas held back at most (a few seconds of many shards)
  size_t held() const { return held_.size(); }

  const MapFeedCounters& counters() const { return counters_; }
  const std::string& lastError() const { return last_error_; }

 private:
  Error rejected(uint64_t& counter, Error error);
  // Applies the held deltas the map no longer awaits a status for, or all of them
  // from the oldest while the oldest has waited shard_status_wait_s (kAll: every one).
  enum class Release { kResolvedOrExpired, kAll };
  void releaseHeld(int64_t now_mono_ns, Release which);
  Expected<ApplyOutcome> applyDecoded(const MapUpdate& update);
  struct Held {
    MapUpdate update;
    int64_t received_mono_ns = 0;
  };
  std::deque<Held> held_;
  WorldMap& map_;
  const MapFeedOptions options_;
  MapUpdateLimits limits_;
  MapFeedCounters counters_;
  struct HeardFusion {
    msg::FusionStatus status;
    int64_t received_mono_ns = 0;
    uint64_t order = 0;  // of arrival, for "newest" and eviction
  };
  std::map<std::string, HeardFusion> fusions_;  // by fusion_id
  uint64_t fusion_order_ = 0;
  int64_t last_update_ns_ = 0;
  std::string last_error_;
};

}  // namespace tessera
