#include "gateway/MapFeed.h"

#include <cmath>

#include "core/Check.h"
#include "core/Clock.h"
#include "dds/GridCodec.h"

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

Expected<ApplyOutcome> MapFeed::onMapUpdate(const msg::MapUpdate& sample) {
  ++counters_.map_updates_received;
  auto update = DecodeMapUpdate(sample, limits_);
  if (!update) {
    map_.reject(update.error().ToString());  // the map counts what never reached it too
    return rejected(counters_.map_updates_rejected, update.error());
  }
  auto outcome = map_.apply(*update);  // counts its own rejections
  if (!outcome) return rejected(counters_.map_updates_rejected, outcome.error());
  if (*outcome != ApplyOutcome::kDuplicate) last_update_ns_ = WallClockNs();
  return outcome;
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

void MapFeed::onFusionStatus(const msg::FusionStatus& sample) {
  ++counters_.fusion_status_received;
  fusion_ = sample;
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
}  // namespace

// The keys /api/status shows (tests and the viewer read sensors, sensors_seen,
// samples_fused, ...): fusion's status as it sent it, then the gateway's feed counters.
void MapFeed::publishStatus() {
  // Whether the map holds everything fusion has fused: every sample fused is in a
  // tessera/map_update written (samples_fused_published), and the map has applied
  // the last one written. Until a fusion status arrives: not caught up.
  uint64_t applied = 0;
  for (const SessionSequence& s : map_.sessions())
    if (s.session_id == fusion_.session_id()) applied = s.last_sequence;
  const uint64_t written = fusion_.map_update_sequence();
  const uint64_t behind = written > applied ? written - applied : 0;
  const bool caught_up = fusion_.session_id() != 0 && behind == 0 &&
                         fusion_.samples_fused_published() == fusion_.samples_fused();
  nlohmann::json sensors = nlohmann::json::array();
  for (const auto& s : fusion_.sensors())
    sensors.push_back({{"sensor_id", s.sensor_id().to_string()},
                       {"source", SourceJson(s)},
                       {"samples_fused", s.samples_fused()},
                       {"last_sequence", s.last_sequence()},
                       {"last_stamp_ns", s.last_stamp_ns()},
                       {"stale", s.stale()},
                       {"alive", s.alive()},
                       {"received_per_s", s.received_per_s()},
                       {"fused_per_s", s.fused_per_s()},
                       {"samples_dropped", s.samples_dropped()},
                       {"queue_depth", s.queue_depth()},
                       {"overflow", s.overflow().to_string()}});
  map_.setFusionStatus({{"sensors", sensors},
                        {"sensors_seen", fusion_.sensors().size()},
                        {"sensors_stale", fusion_.sensors_stale()},
                        {"received_per_s", fusion_.received_per_s()},
                        {"fused_per_s", fusion_.fused_per_s()},
                        {"samples_dropped", fusion_.samples_dropped()},
                        {"latency_ms", {{"p50", fusion_.latency_p50_ms()}, {"p99", fusion_.latency_p99_ms()}}},
                        {"samples_received", fusion_.samples_received()},
                        {"samples_fused", fusion_.samples_fused()},
                        {"samples_rejected", fusion_.samples_rejected()},
                        {"last_update_ns", last_update_ns_},
                        {"fusion_last_error", fusion_.last_error().to_string()},
                        {"errors",
                         {{"grid_chunks_rejected", counters_.grid_chunks_rejected},
                          {"map_updates_rejected", counters_.map_updates_rejected},
                          {"fusion_status_malformed", counters_.fusion_status_malformed},
                          {"last_error", last_error_}}},
                        {"grid_chunks_received", counters_.grid_chunks_received},
                        {"map_updates_received", counters_.map_updates_received},
                        {"map_updates_behind", behind},
                        {"map_caught_up", caught_up}});
}

}  // namespace tessera
