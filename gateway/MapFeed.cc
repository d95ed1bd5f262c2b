#include "gateway/MapFeed.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/Check.h"
#include "core/Clock.h"
#include "dds/GridCodec.h"
#include "gateway/VehicleGroups.h"

namespace tessera {
namespace {

const char* TopicName(FeedTopic topic) {
  switch (topic) {
    case FeedTopic::kMapUpdate:
      return "map update";
    case FeedTopic::kGrid:
      return "grid chunk";
    case FeedTopic::kFusionStatus:
      return "fusion status";
  }
  return "sample";
}

}  // namespace

Status MapFeedOptions::validate() const {
  if (!(cell_m > 0.0) || !std::isfinite(cell_m))
    return MakeError(ErrorKind::kInvalidArgument, "cell_m must be finite and > 0");
  if (!(max_abs_log_odds > 0.0f) || !std::isfinite(max_abs_log_odds))
    return MakeError(ErrorKind::kInvalidArgument, "max_abs_log_odds must be finite and > 0");
  if (!(fusion_live_s > 0.0) || !std::isfinite(fusion_live_s))
    return MakeError(ErrorKind::kInvalidArgument, "fusion_live_s must be finite and > 0");
  if (!(shard_status_wait_s >= 0.0) || !std::isfinite(shard_status_wait_s))
    return MakeError(ErrorKind::kInvalidArgument, "shard_status_wait_s must be finite and >= 0");
  MapUpdateLimits limits;
  limits.cell_m = cell_m;
  return limits.validate();
}

MapFeed::MapFeed(WorldMap& map, MapFeedOptions options) : map_(map), options_(options) {
  TESSERA_CHECK(options_.validate().ok());
  limits_.cell_m = options_.cell_m;
}

Error MapFeed::rejected(uint64_t& counter, Error error) {
  ++counter;
  last_error_ = error.ToString();
  return error;
}

Expected<ApplyOutcome> MapFeed::onMapUpdate(const msg::MapUpdate& sample, int64_t received_mono_ns) {
  ++counters_.map_updates_received;
  auto update = DecodeMapUpdate(sample, limits_);
  if (!update) {
    map_.reject(update.error().ToString());  // the map counts what never reached it too
    return rejected(counters_.map_updates_rejected, update.error());
  }
  // Behind an earlier held delta of its session, or itself awaiting the status that
  // says whether its session is a shard: held, in order.
  const uint64_t session = update->session_id;
  const auto must_wait = [&] {
    return std::any_of(held_.begin(), held_.end(), [&](const Held& h) { return h.update.session_id == session; }) ||
           map_.awaitsShardStatus(session);
  };
  if (must_wait() && held_.size() >= kMaxHeld) releaseHeld(received_mono_ns, Release::kAll);
  if (must_wait()) {
    held_.push_back({std::move(*update), received_mono_ns});
    ++counters_.map_updates_held;
    return ApplyOutcome::kHeld;
  }
  return applyDecoded(*update);
}

Expected<ApplyOutcome> MapFeed::applyDecoded(const MapUpdate& update) {
  auto outcome = map_.apply(update);  // counts its own rejections
  if (!outcome) return rejected(counters_.map_updates_rejected, outcome.error());
  if (*outcome != ApplyOutcome::kDuplicate) last_update_ns_ = WallClockNs();
  return outcome;
}

void MapFeed::releaseHeld(int64_t now_mono_ns, Release which) {
  const int64_t wait_ns = static_cast<int64_t>(options_.shard_status_wait_s * 1e9);
  // Sessions that still wait: their later deltas stay behind their earlier ones.
  std::vector<uint64_t> waiting;
  std::deque<Held> keep;
  for (Held& h : held_) {
    const uint64_t session = h.update.session_id;
    const bool expired = now_mono_ns - h.received_mono_ns >= wait_ns;
    const bool still_waits = std::find(waiting.begin(), waiting.end(), session) != waiting.end() ||
                             (which == Release::kResolvedOrExpired && !expired && map_.awaitsShardStatus(session));
    if (still_waits) {
      if (std::find(waiting.begin(), waiting.end(), session) == waiting.end()) waiting.push_back(session);
      keep.push_back(std::move(h));
      continue;
    }
    (void)applyDecoded(h.update);  // a rejection is counted and kept as the last error
  }
  held_ = std::move(keep);
}

Expected<bool> MapFeed::onGridChunk(const msg::GridChunk& sample) {
  auto chunk = DecodeGridChunk(sample, options_.cell_m, options_.max_abs_log_odds);
  if (!chunk) {
    map_.reject(chunk.error().ToString());
    return rejected(counters_.grid_chunks_rejected, chunk.error());
  }
  ++counters_.grid_chunks_received;
  const bool seeded = map_.seedChunk(chunk->key, chunk->revision, chunk->values->data());
  if (seeded) last_update_ns_ = WallClockNs();
  return seeded;
}

void MapFeed::onFusionStatus(const msg::FusionStatus& sample, int64_t received_mono_ns) {
  ++counters_.fusion_status_received;
  const std::string id = sample.fusion_id().to_string();
  auto it = fusions_.find(id);
  if (it == fusions_.end()) {
    if (fusions_.size() >= kMaxFusions) {  // forget the one heard from longest ago
      auto oldest = std::min_element(fusions_.begin(), fusions_.end(),
                                     [](const auto& a, const auto& b) { return a.second.order < b.second.order; });
      fusions_.erase(oldest);
    }
    it = fusions_.emplace(id, HeardFusion{}).first;
  }
  it->second.status = sample;
  it->second.received_mono_ns = received_mono_ns;
  it->second.order = ++fusion_order_;
  if (sample.session_id() != 0)
    map_.noteShardSession(sample.session_id(), sample.shard_index(), std::max(1, sample.shard_count()));
  if (!held_.empty()) releaseHeld(received_mono_ns, Release::kResolvedOrExpired);
}

Error MapFeed::onMalformed(FeedTopic topic) {
  Error e = MakeError(ErrorKind::kParse, std::string(TopicName(topic)) + ": payload could not be deserialized");
  map_.reject(e.ToString());
  switch (topic) {
    case FeedTopic::kMapUpdate:
      ++counters_.map_updates_received;
      return rejected(counters_.map_updates_rejected, std::move(e));
    case FeedTopic::kGrid:
      return rejected(counters_.grid_chunks_rejected, std::move(e));
    case FeedTopic::kFusionStatus:
      break;
  }
  return rejected(counters_.fusion_status_malformed, std::move(e));
}

namespace {
// A sensor's source counters (tessera/source_status as fusion last received it;
// idl/SourceStatus.idl documents each), or null when fusion has none for it.
nlohmann::json SourceJson(const msg::SensorStat& s) {
  if (!s.source_reported()) return nullptr;
  const msg::SourceStat& c = s.source();
  return {{"kind", s.source_kind().to_string()},
          {"pose_source", s.pose_source().to_string()},
          {"state", s.source_state().to_string()},
          {"received_ns", s.source_received_ns()},
          {"readings_received", c.readings_received()},
          {"readings_published", c.readings_published()},
          {"readings_rejected", c.readings_rejected()},
          {"no_transform", c.no_transform()},
          {"tilted", c.tilted()},
          {"late", c.late()},
          {"no_camera_info", c.no_camera_info()},
          {"transform_seen", c.transform_seen()},
          {"newest_transform_age_s", c.newest_transform_age_s()}};
}

// Fusion's rejections of the sensor's samples by reason (fusion/RejectReason.h).
nlohmann::json RejectedByReasonJson(const msg::SensorStat& s) {
  return {{"undecodable", s.samples_rejected_undecodable()},
          {"invalid", s.samples_rejected_invalid()},
          {"out_of_order", s.samples_rejected_out_of_order()},
          {"other", s.samples_rejected_other()}};
}

// One of fusion's histograms: its finite bounds (ms), cumulative counts (one per
// bound, +Inf last), sum (ms) and count; null before fusion sent one.
nlohmann::json HistogramJson(const msg::FusionStatus& f, const std::vector<uint64_t>& buckets, double sum_ms,
                             uint64_t count) {
  if (f.histogram_bounds_ms().empty() || buckets.size() != f.histogram_bounds_ms().size() + 1) return nullptr;
  return {{"bounds_ms", f.histogram_bounds_ms()}, {"buckets", buckets}, {"sum_ms", sum_ms}, {"count", count}};
}

Pose2 ToPose(const msg::Pose2D& p) { return {p.x_m(), p.y_m(), p.yaw_rad()}; }

nlohmann::json PoseJson(const Pose2& p) { return {{"x_m", p.x_m}, {"y_m", p.y_m}, {"yaw_rad", p.yaw_rad}}; }

// As the map shows sessions (WorldMap::status).
std::string Hex(uint64_t v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

// How far the map is behind one fusion: every sample it fused is in a
// tessera/map_update written (samples_fused_published), and the map has applied the
// last one written in its session. A fusion that has written nothing yet (it fused
// nothing) is caught up with.
struct CatchUp {
  uint64_t behind = 0;
  bool caught_up = false;
};
CatchUp CatchUpWith(const msg::FusionStatus& f, const std::vector<SessionSequence>& applied_sessions) {
  uint64_t applied = 0;
  for (const SessionSequence& s : applied_sessions)
    if (s.session_id == f.session_id()) applied = s.last_sequence;
  const uint64_t written = f.map_update_sequence();
  CatchUp c;
  c.behind = written > applied ? written - applied : 0;
  c.caught_up = f.session_id() != 0 && c.behind == 0 && f.samples_fused_published() == f.samples_fused();
  return c;
}
}  // namespace

// The keys /api/status shows (tests and the viewer read sensors, sensors_seen,
// samples_fused, ...): fusion's status as it sent it, then the gateway's feed counters.
void MapFeed::releaseAllHeld(int64_t now_mono_ns) { releaseHeld(now_mono_ns, Release::kAll); }

void MapFeed::publishStatus(int64_t now_mono_ns) {
  if (!held_.empty()) releaseHeld(now_mono_ns, Release::kResolvedOrExpired);
  const auto live = [&](const HeardFusion& f) {
    return static_cast<double>(now_mono_ns - f.received_mono_ns) * 1e-9 <= options_.fusion_live_s;
  };
  const HeardFusion* primary = nullptr;
  for (const auto& [id, f] : fusions_) {
    if (primary == nullptr) {
      primary = &f;
    } else if (live(f) != live(*primary)) {
      if (live(f)) primary = &f;
    } else if (live(f) && f.status.shard_index() != primary->status.shard_index()) {
      if (f.status.shard_index() < primary->status.shard_index()) primary = &f;
    } else if (f.order > primary->order) {
      primary = &f;
    }
  }
  static const msg::FusionStatus kNoFusion;  // before any status: zeros, not caught up
  const msg::FusionStatus& fusion = primary != nullptr ? primary->status : kNoFusion;
  // Whether the map holds everything fusion has fused: for every live fusion (each
  // shard's own session), or the one above when none is live.
  const std::vector<SessionSequence> applied_sessions = map_.sessions();
  uint64_t behind = 0;
  bool caught_up = primary != nullptr;
  nlohmann::json shards = nlohmann::json::array();
  std::vector<const HeardFusion*> heard;
  for (const auto& [id, f] : fusions_) heard.push_back(&f);
  const auto shard_of = [](const HeardFusion* f) {
    return std::make_pair(std::max(1, f->status.shard_count()), f->status.shard_index());
  };
  std::sort(heard.begin(), heard.end(), [&](const HeardFusion* a, const HeardFusion* b) {
    return shard_of(a) != shard_of(b) ? shard_of(a) < shard_of(b) : a->order > b->order;
  });
  for (const HeardFusion* f : heard) {
    const msg::FusionStatus& s = f->status;
    const CatchUp c = CatchUpWith(s, applied_sessions);
    const bool is_live = live(*f);
    if (is_live || (f == primary && !live(*primary))) {
      behind += c.behind;
      caught_up = caught_up && c.caught_up;
    }
    shards.push_back({{"shard", s.shard_index()},
                      {"count", shard_of(f).first},
                      {"fusion_id", s.fusion_id().to_string()},
                      {"session_id", Hex(s.session_id())},
                      {"live", is_live},
                      {"last_status_age_s", static_cast<double>(now_mono_ns - f->received_mono_ns) * 1e-9},
                      {"samples_received", s.samples_received()},
                      {"samples_fused", s.samples_fused()},
                      {"samples_foreign", s.samples_foreign()},
                      {"chunks_resident", s.chunks_resident()},
                      {"map_updates_behind", c.behind},
                      {"map_caught_up", c.caught_up}});
  }
  // Vehicles first: each sensor names its own.
  std::vector<SensorVehiclePose> posed;
  std::vector<size_t> posed_index;  // into fusion.sensors()
  for (size_t i = 0; i < fusion.sensors().size(); ++i) {
    const msg::SensorStat& s = fusion.sensors()[i];
    if (!s.pose_known()) continue;
    posed.push_back({s.sensor_id().to_string(), s.last_received_ns(), ToPose(s.T_world_vehicle())});
    posed_index.push_back(i);
  }
  std::vector<std::string> vehicle_of(fusion.sensors().size());
  nlohmann::json vehicles = nlohmann::json::array();
  for (const VehicleGroup& g : GroupSensorsIntoVehicles(posed, VehicleGroupingOptions{})) {
    nlohmann::json ids = nlohmann::json::array();
    for (size_t k : g.sensors) {
      vehicle_of[posed_index[k]] = g.vehicle_id;
      ids.push_back(posed[k].sensor_id);
    }
    vehicles.push_back({{"vehicle_id", g.vehicle_id},
                        {"sensors", std::move(ids)},
                        {"T_world_vehicle", PoseJson(g.T_world_vehicle)},
                        {"last_sample_ns", g.last_received_ns}});
  }
  nlohmann::json sensors = nlohmann::json::array();
  for (size_t i = 0; i < fusion.sensors().size(); ++i) {
    const msg::SensorStat& s = fusion.sensors()[i];
    const bool posed_now = s.pose_known();
    sensors.push_back({{"sensor_id", s.sensor_id().to_string()},
                       {"source", SourceJson(s)},
                       {"samples_received", s.samples_received()},
                       {"samples_fused", s.samples_fused()},
                       {"samples_rejected", s.samples_rejected()},
                       {"rejected_by_reason", RejectedByReasonJson(s)},
                       {"last_sequence", s.last_sequence()},
                       {"last_stamp_ns", s.last_stamp_ns()},
                       {"last_sample_ns", s.last_received_ns()},
                       {"stale", s.stale()},
                       {"alive", s.alive()},
                       {"received_per_s", s.received_per_s()},
                       {"fused_per_s", s.fused_per_s()},
                       {"samples_dropped", s.samples_dropped()},
                       {"queue_depth", s.queue_depth()},
                       {"overflow", s.overflow().to_string()},
                       {"vehicle_id", posed_now ? nlohmann::json(vehicle_of[i]) : nlohmann::json(nullptr)},
                       {"T_world_sensor", posed_now ? PoseJson(ToPose(s.T_world_sensor())) : nlohmann::json(nullptr)},
                       {"T_world_vehicle", posed_now ? PoseJson(ToPose(s.T_world_vehicle())) : nlohmann::json(nullptr)},
                       {"fov", posed_now ? nlohmann::json{{"first_angle_rad", s.fov_first_angle_rad()},
                                                          {"span_rad", s.fov_span_rad()},
                                                          {"max_range_m", s.max_range_m()}}
                                         : nlohmann::json(nullptr)}});
  }
  map_.setFusionStatus({{"sensors", sensors},
                        {"vehicles", vehicles},
                        {"fusion_stamp_ns", fusion.stamp_ns()},
                        {"sensors_seen", fusion.sensors().size()},
                        {"sensors_stale", fusion.sensors_stale()},
                        {"received_per_s", fusion.received_per_s()},
                        {"fused_per_s", fusion.fused_per_s()},
                        {"samples_dropped", fusion.samples_dropped()},
                        {"latency_ms", {{"p50", fusion.latency_p50_ms()}, {"p99", fusion.latency_p99_ms()}}},
                        {"latency_histogram_ms", HistogramJson(fusion, fusion.latency_buckets(),
                                                               fusion.latency_sum_ms(), fusion.latency_count())},
                        {"warp_histogram_ms",
                         HistogramJson(fusion, fusion.warp_buckets(), fusion.warp_sum_ms(), fusion.warp_count())},
                        {"queue_depth", fusion.queue_depth()},
                        {"samples_received", fusion.samples_received()},
                        {"samples_fused", fusion.samples_fused()},
                        {"samples_rejected", fusion.samples_rejected()},
                        {"last_update_ns", last_update_ns_},
                        {"fusion_last_error", fusion.last_error().to_string()},
                        {"errors",
                         {{"grid_chunks_rejected", counters_.grid_chunks_rejected},
                          {"map_updates_rejected", counters_.map_updates_rejected},
                          {"fusion_status_malformed", counters_.fusion_status_malformed},
                          {"last_error", last_error_}}},
                        {"grid_chunks_received", counters_.grid_chunks_received},
                        {"map_updates_received", counters_.map_updates_received},
                        {"map_updates_held", counters_.map_updates_held},
                        {"map_updates_holding", held_.size()},
                        {"map_updates_behind", behind},
                        {"map_caught_up", caught_up},
                        {"fusion_shards", std::move(shards)}});
}

}  // namespace tessera
