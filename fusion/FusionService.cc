#include "fusion/FusionService.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/LogEscape.h"
#include "core/Utf8.h"
#include "core/VehicleName.h"
#include "fusion/FieldOfView.h"
#include "fusion/ThreadCpu.h"

namespace tessera {

Status FusionServiceOptions::validate() const {
  if (auto s = fuser.validate(); !s) return s;
  if (auto s = queues.validate(); !s) return s;
  if (auto s = health.validate(); !s) return s;
  if (auto s = window.validate(fuser.cell_m); !s) return s;
  if (!(evict_radius_m >= 0.0 && evict_radius_m <= 1e6))
    return MakeError(ErrorKind::kInvalidArgument, "evict_radius_m must be in [0, 1e6] m");
  if (!(evict_anchor_idle_s > 0.0 && evict_anchor_idle_s <= 1e6))
    return MakeError(ErrorKind::kInvalidArgument, "evict_anchor_idle_s must be in ]0, 1e6] s");
  if (max_batch < 1 || max_batch > FusionService::kMaxBatchLimit)
    return MakeError(ErrorKind::kInvalidArgument,
                     "max_batch must be in 1.." + std::to_string(FusionService::kMaxBatchLimit));
  if (delivery == ModelDelivery::kShardFiltered && !(fuser.shard && fuser.shard->shard_count > 1))
    return MakeError(ErrorKind::kInvalidArgument, "filtered model delivery needs a shard of two or more (--shard I/N)");
  return OkStatus();
}

const char* ToString(ModelDelivery d) {
  switch (d) {
    case ModelDelivery::kEvery: return "every";
    case ModelDelivery::kShardFiltered: return "shard-filtered";
  }
  return "?";
}

FusionService::FusionService(FusionServiceOptions options, std::vector<std::unique_ptr<WarpBackend>> lanes,
                             FusionModelDecoder& decoder, FusionSink& sink, FusionClock clock)
    : o_(std::move(options)),
      decoder_(decoder),
      sink_(sink),
      clock_(std::move(clock)),
      fuser_(o_.fuser, std::move(lanes)),
      queues_(o_.queues, o_.overflow == OverflowMode::kNewestWins ? OverflowPolicy::kNewestWins
                                                                   : OverflowPolicy::kBackPressure),
      health_(o_.health),
      window_(o_.window, o_.fuser.cell_m) {
  std::random_device rd;
  while (session_id_ == 0) session_id_ = (static_cast<uint64_t>(rd()) << 32) ^ rd();
}

size_t FusionService::takeBudget(const std::string& sensor_id) const {
  return queues_.policy(sensor_id) == OverflowPolicy::kNewestWins ? kNewestWinsPerPass : queues_.room(sensor_id);
}

void FusionService::accept(const std::string& id, uint64_t seq, const WriterKey& writer,
                           std::unique_ptr<EncodedModel> wire, int64_t now_wall_ns, int64_t now_mono_ns) {
  ++received_;
  received_rate_.add(now_mono_ns);
  SensorRecord& r = sensors_[id];
  ++r.received;
  r.received_rate.add(now_mono_ns);
  r.last_received_ns = now_wall_ns;
  if (r.last_received_sequence > 0 && seq > r.last_received_sequence + 1 && seq != 1 &&
      o_.delivery == ModelDelivery::kShardFiltered) {
    r.not_delivered += seq - r.last_received_sequence - 1;
  } else if (r.last_received_sequence > 0 && seq > r.last_received_sequence + 1 && seq != 1) {
    r.source_gaps += seq - r.last_received_sequence - 1;
    if (o_.overflow == OverflowMode::kAuto && queues_.policy(id) == OverflowPolicy::kBackPressure) {
      queues_.setPolicy(id, OverflowPolicy::kNewestWins);
      sink_.note(EscapeForLog("sensor '" + id + "' drops models itself (sequence " + std::to_string(seq) + " after " +
                 std::to_string(r.last_received_sequence) + "): newest-wins"));
    }
  }
  r.last_received_sequence = seq;
  health_.onSample(id, writer, now_mono_ns);
  Queued q;
  q.wire = std::move(wire);
  q.received_ns = now_wall_ns;
  if (auto v = writer_vehicle_.find(writer); v != writer_vehicle_.end()) q.vehicle = v->second;
  queues_.push(id, std::move(q));
}

void FusionService::onWriterUserData(const WriterKey& writer, std::string_view user_data) {
  const VehicleTag tag = ParseVehicleUserData(user_data);
  if (tag.kind == VehicleTagKind::kMalformed) {
    // The first and then one line per 1000: what a peer announces must not flood the log.
    if (++vehicle_tags_malformed_ % 1000 == 1)
      sink_.note("a sensor model writer's user data starts " + std::string(kVehicleUserDataPrefix) +
                 " but names no valid vehicle: its models follow no vehicle (" +
                 std::to_string(vehicle_tags_malformed_) + " so far)");
  }
  if (tag.kind != VehicleTagKind::kVehicle) {
    writer_vehicle_.erase(writer);
    return;
  }
  auto it = writer_vehicle_.find(writer);
  if (it == writer_vehicle_.end() && writer_vehicle_.size() >= kMaxVehicleWriters) {
    if (++vehicle_writers_refused_ % 1000 == 1)
      sink_.note(EscapeForLog("more than " + std::to_string(kMaxVehicleWriters) +
                 " sensor model writers name a vehicle: a writer of vehicle '" + tag.name +
                 "' follows none (" + std::to_string(vehicle_writers_refused_) + " so far)"));
    return;
  }
  writer_vehicle_[writer] = tag.name;
}

void FusionService::onWriterRemoved(const WriterKey& writer) {
  if (!writer_vehicle_.count(writer)) return;
  removed_writers_.push_back(writer);
  if (removed_writers_.size() > kRemovedWritersKept) {
    writer_vehicle_.erase(removed_writers_.front());
    removed_writers_.pop_front();
  }
}

const RollingWindow* FusionService::vehicleWindow(const std::string& vehicle) const {
  auto it = vehicles_.find(vehicle);
  return it == vehicles_.end() ? nullptr : &it->second.window;
}

void FusionService::rejectUnreadable(const std::string& reason) {
  ++received_;
  ++rejected_on_decode_;
  last_error_ = reason;
}

void FusionService::rejectIdentity(const std::string& reason) {
  ++received_;
  ++rejected_identity_;
  last_error_ = reason;
  // The first refusal and then one line per 1000: a host that forges at full rate
  // must not flood the log (the counter has them all).
  if (rejected_identity_ % 1000 == 1)
    sink_.note(EscapeForLog("rejected sample: " + reason + " (" + std::to_string(rejected_identity_) +
               " identity mismatches so far)"));
}

void FusionService::onSourceStatus(const std::string& id, SourceStatusReport status) {
  ++source_status_received_;
  const double age_s = status.stat.newest_transform_age_s;
  std::string error;
  if (id.empty() || id.size() > kMaxSensorIdChars)
    error = "source status: sensor id must have 1.." + std::to_string(kMaxSensorIdChars) + " characters";
  else if (!IsUtf8(id))
    error = "source status: sensor id '" + id + "' is not UTF-8";
  else if (!std::isfinite(age_s) || age_s < 0.0)
    error = "source status of sensor '" + id + "': newest_transform_age_s must be finite and >= 0";
  if (!error.empty()) {
    ++source_status_rejected_;
    last_error_ = error;
    // The first refusal and then one line per 1000, as for identity mismatches.
    if (source_status_rejected_ % 1000 == 1) sink_.note(EscapeForLog("rejected " + error));
    return;
  }
  auto it = sources_.find(id);
  if (it == sources_.end() && sources_.size() >= kMaxSourceSensors) {
    // O(kMaxSourceSensors), only when a new sensor arrives at the bound.
    auto oldest = std::min_element(sources_.begin(), sources_.end(), [](const auto& a, const auto& b) {
      return a.second.received_ns < b.second.received_ns;
    });
    sources_.erase(oldest);
    if (++source_status_evicted_ % 1000 == 1)
      sink_.note("more than " + std::to_string(kMaxSourceSensors) +
                 " sensors report their source status: the one heard from longest ago is forgotten (" +
                 std::to_string(source_status_evicted_) + " so far)");
  }
  // Filtered delivery: a sensor that published since its last status is not silent,
  // whether or not any of those models could touch this shard.
  if (o_.delivery == ModelDelivery::kShardFiltered && it != sources_.end() &&
      status.stat.readings_published > it->second.stat.readings_published)
    health_.onProgress(id, clock_.monotonic_ns());
  sources_[id] = std::move(status);
}

void FusionService::reject(const std::string& error) {
  last_error_ = error;
  sink_.note(EscapeForLog("rejected sample: " + last_error_));
}

size_t FusionService::fuseBatch() {
  batch_.clear();
  while (batch_.size() < o_.max_batch) {
    auto p = queues_.popRoundRobin();
    if (!p) break;
    batch_.push_back(std::move(*p));
  }
  if (batch_.empty()) return 0;
  // Decoding runs on the fuser's lanes, one decoder slot per item; rejections and
  // rates are counted here, in order, as each sample reaches the grid.
  fuser_.fuseBatch(
      batch_.size(),
      [this](size_t i) -> Expected<const SensorModelSample*> { return decoder_.decode(i, *batch_[i].sample.wire); },
      [this](size_t i, const SensorModelSample* sample, const Status& st) {
        const std::string& id = batch_[i].sensor_id;
        if (sample == nullptr) {  // never reaches the grid
          ++rejected_on_decode_;
          countRejection(sensors_[id], RejectReason::kUndecodable);
          reject(st.ok() ? std::string("sensor model sample: not decoded") : st.error().ToString());
          return;
        }
        afterFuse(id, batch_[i].sample.vehicle, *sample, st);
      },
      &loop_laps_);
  return batch_.size();
}

void FusionService::afterFuse(const std::string& id, const std::string& vehicle, const SensorModelSample& sample,
                              const Status& st) {
  SensorRecord& r = sensors_[id];
  if (!st) {
    bool broke_order_rules = false;
    if (auto fc = fuser_.sensors().find(id); fc != fuser_.sensors().end()) {
      const uint64_t order = fc->second.out_of_order + fc->second.bad_stamp;
      broke_order_rules = order > r.order_rule_rejections_seen;
      r.order_rule_rejections_seen = order;
    }
    countRejection(r, ClassifyFuseRejection(st.error(), broke_order_rules));
    reject(st.error().ToString());
    return;
  }
  // A foreign sample (sharded: not this shard's) is not in the grid, so it has no
  // latency and no fused rate; its pose still places the window, as in every shard.
  const bool foreign = fuser_.counters().foreign != foreign_seen_;
  foreign_seen_ = fuser_.counters().foreign;
  const int64_t now_mono = clock_.monotonic_ns();
  if (!foreign) r.fused_rate.add(now_mono);
  r.pose_known = true;
  r.pose_mono_ns = now_mono;
  r.T_world_vehicle = sample.T_world_vehicle;
  r.T_vehicle_sensor = sample.T_vehicle_sensor;
  r.beams = sample.model.beams();
  r.max_range_m = sample.model.radial().maxRange();
  if (!foreign) {
    fused_rate_.add(now_mono);
    if (sample.stamp_ns > 0) recordLatency(sample.stamp_ns, now_mono);
  }
  if ((o_.follow_sensor.empty() || o_.follow_sensor == id) && sample.stamp_ns >= vehicle_stamp_ns_) {
    T_world_vehicle_ = sample.T_world_vehicle;
    vehicle_stamp_ns_ = sample.stamp_ns;
    if (window_.follow(T_world_vehicle_->x_m, T_world_vehicle_->y_m) == WindowChange::kMoved) window_moved_ = true;
  }
  if (!vehicle.empty()) followVehicle(vehicle, sample);
}

void FusionService::followVehicle(const std::string& vehicle, const SensorModelSample& sample) {
  auto it = vehicles_.find(vehicle);
  if (it == vehicles_.end()) {
    if (vehicles_.size() >= kMaxVehicles) {
      // Each window holds a raster of the window's size: the bound caps that memory.
      if (++vehicle_samples_refused_ == 1)
        sink_.note(EscapeForLog("more than " + std::to_string(kMaxVehicles) + " vehicles: vehicle '" + vehicle +
                   "' and any later one get no map window (their models are fused)"));
      return;
    }
    it = vehicles_.emplace(vehicle, VehicleWindow(o_.window, o_.fuser.cell_m)).first;
    // Its writers, on first sight; a vehicle whose writers cannot be made keeps its
    // place (no retry per model) and publishes nothing.
    it->second.open = sink_.openVehicleWindow(vehicle);
    if (!it->second.open) sink_.note(EscapeForLog("vehicle '" + vehicle + "': no map window writers, no rt/" +
                                                  vehicle + "/map"));
  }
  VehicleWindow& w = it->second;
  if (sample.stamp_ns < w.pose_stamp_ns) return;
  w.pose_stamp_ns = sample.stamp_ns;
  if (w.window.follow(sample.T_world_vehicle.x_m, sample.T_world_vehicle.y_m) == WindowChange::kMoved) w.moved = true;
}

void FusionService::countRejection(SensorRecord& r, RejectReason reason) {
  ++r.rejected;
  ++r.rejected_by_reason[static_cast<size_t>(reason)];
}

// Sensor stamp (wall clock, set just before its write) to the model in the grid.
void FusionService::recordLatency(int64_t stamp_ns, int64_t now_mono_ns) {
  const double ms = static_cast<double>(clock_.wall_ns() - stamp_ns) * 1e-6;
  if (ms < 0.0) return;
  latency_.add(ms);
  // The worst latency of each second since the first fused sample (the stats
  // file's latency_max_ms_per_s): tells a cold-start tail from a stall later on.
  if (first_fused_mono_ns_ == 0) first_fused_mono_ns_ = now_mono_ns;
  const size_t second = static_cast<size_t>((now_mono_ns - first_fused_mono_ns_) / 1000000000);
  if (second >= kLatencySecondsKept) return;
  if (latency_max_per_s_.size() <= second) latency_max_per_s_.resize(second + 1, 0.0);
  latency_max_per_s_[second] = std::max(latency_max_per_s_[second], ms);
}

namespace {
// The CPU time of the calling (loop) thread, the fuser's other lanes and the process.
// The process is read first at the start and last at the end, so that its span holds
// the threads' spans and "other" is never negative.
enum class ProcessRead { kFirst, kLast };
FusionThreadsCpu ReadThreadsCpu(const GridFuser& fuser, ProcessRead when) {
  FusionThreadsCpu c;
  if (when == ProcessRead::kFirst) c.process_ms = static_cast<double>(ProcessCpuNs()) * 1e-6;
  const std::optional<int64_t> loop = ThreadCpuNs(pthread_self()), lanes = fuser.laneThreadsCpuNs();
  if (when == ProcessRead::kLast) c.process_ms = static_cast<double>(ProcessCpuNs()) * 1e-6;
  c.measured = loop.has_value() && lanes.has_value();
  c.loop_ms = static_cast<double>(loop.value_or(0)) * 1e-6;
  c.lanes_ms = static_cast<double>(lanes.value_or(0)) * 1e-6;
  return c;
}
}  // namespace

void FusionService::start(int64_t now_mono_ns) {
  // Start-up (heap prefault, DDS discovery) is not the loop's cost: both the stage
  // times and the thread CPU count from here.
  cpu_at_start_ = ReadThreadsCpu(fuser_, ProcessRead::kFirst);
  loop_laps_.start(MonotonicClockNs());
  next_publish_ = now_mono_ns + static_cast<int64_t>(1e9 / o_.publish_hz);
  next_map_ = now_mono_ns + static_cast<int64_t>(1e9 / o_.map_hz);
  next_status_ = now_mono_ns;
  next_health_ = now_mono_ns;
}

int64_t FusionService::nextDueNs() const { return std::min({next_publish_, next_map_, next_status_, next_health_}); }

void FusionService::publishDue(int64_t t) {
  if (t < nextDueNs()) return;  // most calls: no clock read for the stage times
  lap(FusionStage::kQueue);
  if (t >= next_publish_) {
    next_publish_ = t + static_cast<int64_t>(1e9 / o_.publish_hz);
    publishGrid();
    lap(FusionStage::kPublish);
  }
  if (t >= next_map_) {
    next_map_ = t + static_cast<int64_t>(1e9 / o_.map_hz);
    publishMap(clock_.wall_ns());
    lap(FusionStage::kPublish);
  }
  if (t >= next_health_) {
    next_health_ = t + kHealthPeriodNs;
    checkHealth(t);
    lap(FusionStage::kStatus);
  }
  if (t >= next_status_) {
    next_status_ = t + static_cast<int64_t>(1e9 / o_.status_hz);
    // Whatever is fused goes out before the status: a status says how much of what
    // was fused is published (samples_fused_published), and with models arriving in
    // step with the status there would otherwise always be one fused and not
    // published, so that a gateway would never see fusion caught up.
    if (fused_published_ != fuser_.counters().fused) {
      publishGrid();
      lap(FusionStage::kPublish);
    }
    publishStatus(t);
    lap(FusionStage::kStatus);
  }
}

void FusionService::finish() {
  while (fuseBatch() > 0) {
  }
  lap(FusionStage::kQueue);
  publishGrid();
  publishMap(clock_.wall_ns());
  lap(FusionStage::kPublish);
  publishStatus(clock_.monotonic_ns());
  lap(FusionStage::kStatus);
  // The lanes' threads still run (the fuser owns them), and this is the loop thread.
  const FusionThreadsCpu end = ReadThreadsCpu(fuser_, ProcessRead::kLast);
  threads_cpu_.measured = end.measured && cpu_at_start_.measured;
  threads_cpu_.loop_ms = end.loop_ms - cpu_at_start_.loop_ms;
  threads_cpu_.lanes_ms = end.lanes_ms - cpu_at_start_.lanes_ms;
  threads_cpu_.process_ms = end.process_ms - cpu_at_start_.process_ms;
}

void FusionService::syncGrid() {
  if (auto s = fuser_.syncResident(); !s) {
    last_error_ = s.error().ToString();
    sink_.note(EscapeForLog(last_error_));
  }
}

void FusionService::publishGrid() {
  syncGrid();  // every model fused so far in the WorldGrid, which everything below reads
  const int64_t stamp = clock_.wall_ns();
  const std::vector<ChunkKey> dirty = fuser_.grid().takeDirty();
  fused_published_ = fuser_.counters().fused;  // every change they made is in `dirty`
  std::vector<std::pair<ChunkKey, uint64_t>> published;  // with their grid revision
  published.reserve(dirty.size());
  for (const ChunkKey& key : dirty) {
    if (sink_.publishChunk(key, *fuser_.grid().findChunk(key), fuser_.grid().cellSize(), ++revision_, stamp))
      ++chunks_published_;
    published.emplace_back(key, revision_);
  }
  publishWorldUpdates(published, stamp);
  map_updates_published_ += refreshWindow(
      window_, raster_, window_moved_, map_load_ns_, dirty, stamp,
      [&] {
        if (sink_.publishWindow(raster_, window_, stamp, map_load_ns_)) ++maps_published_;
      },
      [&](const std::vector<int8_t>& cells, const RasterRect& r) { return sink_.publishWindowUpdate(cells, r, stamp); });
  for (auto& [name, w] : vehicles_) {
    if (!w.open) continue;
    refreshWindow(
        w.window, w.raster, w.moved, w.map_load_ns, dirty, stamp,
        [&, &name = name, &w = w] { sink_.publishVehicleWindow(name, w.raster, w.window, stamp, w.map_load_ns); },
        [&, &name = name](const std::vector<int8_t>& cells, const RasterRect& r) {
          return sink_.publishVehicleWindowUpdate(name, cells, r, stamp);
        });
  }
  evictFarChunks();
}

uint64_t FusionService::refreshWindow(const RollingWindow& window, std::vector<int8_t>& raster, bool& moved,
                                      int64_t& map_load_ns, const std::vector<ChunkKey>& dirty, int64_t stamp,
                                      const std::function<void()>& publish_map,
                                      const std::function<bool(const std::vector<int8_t>&, const RasterRect&)>&
                                          publish_update) {
  if (!window.placed()) return 0;
  if (moved || raster.empty()) {
    raster = RasterizeOccupancy(fuser_.grid(), window.bounds());
    map_load_ns = stamp;
    publish_map();  // updates are offsets into this geometry
    moved = false;
    return 0;
  }
  uint64_t updates = 0;
  for (const ChunkKey& key : dirty) {
    bool changed = false;
    const RasterRect r = UpdateRasterChunk(fuser_.grid(), window.bounds(), key, raster, &changed);
    if (!changed) continue;
    if (publish_update(CropRaster(raster, window.widthCells(), r), r)) ++updates;
  }
  return updates;
}

// Chunks far from the vehicle are published and the gateway keeps them: they leave
// fusion's grid and the published history, so memory stays bounded.
void FusionService::evictFarChunks() {
  if (o_.evict_radius_m <= 0.0) return;
  // Every vehicle heard lately anchors its disc; sensors of one vehicle share one
  // anchor (within a metre), so the check costs chunks x vehicles, not x sensors.
  const int64_t now_mono = clock_.monotonic_ns();
  const auto idle_ns = static_cast<int64_t>(o_.evict_anchor_idle_s * 1e9);
  evict_anchors_.clear();
  for (const auto& [id, r] : sensors_) {
    if (!r.pose_known || now_mono - r.pose_mono_ns > idle_ns) continue;
    const GridFuser::EvictAnchor a{r.T_world_vehicle.x_m, r.T_world_vehicle.y_m};
    const bool known = std::any_of(evict_anchors_.begin(), evict_anchors_.end(), [&](const GridFuser::EvictAnchor& b) {
      return (a.x_m - b.x_m) * (a.x_m - b.x_m) + (a.y_m - b.y_m) * (a.y_m - b.y_m) <= 1.0;
    });
    if (!known) evict_anchors_.push_back(a);
  }
  const size_t min_evictable = std::max<size_t>(16, fuser_.grid().chunkCount() / 10);  // amortise the rebuild
  for (const ChunkKey& k : fuser_.evictChunksFarFrom(evict_anchors_, o_.evict_radius_m, min_evictable)) {
    sink_.retireChunk(k);
    map_deltas_.forget(k);  // seen again later, it is published from unknown (docs/persistence.md)
  }
}

// tessera/map_update: the deltas of the chunks just published on tessera/grid (same
// revisions), at most kMaxChunksPerMapUpdate chunks a sample.
void FusionService::publishWorldUpdates(const std::vector<std::pair<ChunkKey, uint64_t>>& published,
                                        int64_t stamp_ns) {
  MapUpdate u;
  u.session_id = session_id_;
  u.stamp_ns = stamp_ns;
  u.cell_m = fuser_.grid().cellSize();
  u.clamp_log_odds = o_.fuser.clamp_log_odds;
  for (const auto& [key, revision] : published) {
    ChunkDelta d;
    if (!map_deltas_.diff(key, fuser_.grid().findChunk(key)->data(), revision, d)) continue;
    u.chunks.push_back(std::move(d));
    if (u.chunks.size() == kMaxChunksPerMapUpdate) writeWorldUpdate(u);
  }
  if (!u.chunks.empty()) writeWorldUpdate(u);
}

void FusionService::writeWorldUpdate(MapUpdate& u) {
  u.sequence = ++world_update_sequence_;
  world_update_chunks_ += u.chunks.size();
  const MapUpdateWrite w = sink_.publishMapUpdate(u);
  world_update_bytes_ += w.serialized_bytes;
  // A reliable keep-last writer does not block on a slow gateway; a gateway that
  // falls more than the history behind sees a sequence gap (counted there).
  if (!w.written) {
    last_error_ = "tessera/map_update: write failed for sequence " + std::to_string(u.sequence);
    sink_.note(EscapeForLog(last_error_));
  }
  u.chunks.clear();
}

void FusionService::publishMap(int64_t stamp_ns) {
  if (window_.placed() && sink_.publishWindow(raster_, window_, stamp_ns, map_load_ns_)) ++maps_published_;
  for (const auto& [name, w] : vehicles_)
    if (w.open && w.window.placed() && !w.raster.empty())
      sink_.publishVehicleWindow(name, w.raster, w.window, stamp_ns, w.map_load_ns);
}

SensorStatReport FusionService::statOf(const std::string& id, int64_t now_mono_ns) const {
  SensorStatReport s;
  s.sensor_id = id;
  auto fc = fuser_.sensors().find(id);
  if (fc != fuser_.sensors().end()) {
    s.samples_fused = fc->second.fused;
    s.last_sequence = fc->second.last_sequence;
    s.last_stamp_ns = fc->second.last_stamp_ns;
  }
  // A sensor known only by its source status has no record: its model counters stay 0.
  if (auto it = sensors_.find(id); it != sensors_.end()) {
    const SensorRecord& r = it->second;
    s.last_received_ns = r.last_received_ns;
    s.samples_received = r.received;
    s.samples_rejected = r.rejected;
    s.rejected_by_reason = r.rejected_by_reason;
    s.source_gaps = r.source_gaps;
    s.received_per_s = static_cast<float>(r.received_rate.ratePerSecond(now_mono_ns));
    s.fused_per_s = static_cast<float>(r.fused_rate.ratePerSecond(now_mono_ns));
    if (r.pose_known) {
      s.pose_known = true;
      s.T_world_vehicle = r.T_world_vehicle;
      s.T_world_sensor = r.T_world_vehicle * r.T_vehicle_sensor;
      const FieldOfView fov = FieldOfViewOf(r.beams);
      s.fov_first_angle_rad = fov.first_angle_rad;
      s.fov_span_rad = fov.span_rad;
      s.max_range_m = r.max_range_m;
    }
  }
  s.stale = health_.stale(id, now_mono_ns);
  s.alive = health_.alive(id);
  if (const SensorQueueCounters* q = queues_.counters(id)) {
    s.samples_dropped = q->dropped;
    s.queue_depth = static_cast<uint16_t>(q->depth);
  }
  s.overflow = ToString(queues_.policy(id));
  if (auto it = sources_.find(id); it != sources_.end()) {
    s.source_reported = true;
    s.source = it->second;
  }
  return s;
}

std::vector<std::string> FusionService::reportedSensors() const {
  std::vector<std::string> ids;
  ids.reserve(sensors_.size() + sources_.size());
  for (const auto& [id, r] : sensors_) ids.push_back(id);
  for (const auto& [id, src] : sources_)
    if (!sensors_.count(id)) ids.push_back(id);
  std::sort(ids.begin(), ids.end());
  return ids;
}

void FusionService::checkHealth(int64_t now_mono_ns) {
  for (auto& [id, r] : sensors_) {
    if (const SensorQueueCounters* q = queues_.counters(id); q != nullptr && q->depth > 0)
      health_.onBacklog(id, now_mono_ns);
    const bool stale = health_.stale(id, now_mono_ns), alive = health_.alive(id);
    if (r.published_health == std::make_pair(stale, alive)) continue;
    if (!r.published_health || r.published_health->first != stale)
      sink_.note(EscapeForLog("sensor '" + id + "' is " +
                 (stale ? std::string("stale: ") + ToString(health_.staleReason(id, now_mono_ns)) : std::string("live"))));
    r.published_health = std::make_pair(stale, alive);
    const int64_t stamp = clock_.wall_ns();
    sink_.publishSensorStatus(o_.fusion_id, stamp, statOf(id, now_mono_ns));
  }
}

void FusionService::publishStatus(int64_t now_mono_ns) {
  FusionStatusReport st;
  st.fusion_id = o_.fusion_id;
  st.stamp_ns = clock_.wall_ns();
  st.samples_received = received_;
  st.samples_fused = fuser_.counters().fused;
  st.samples_rejected = fuser_.counters().rejected + rejected_on_decode_ + rejected_identity_;
  st.chunks_published = chunks_published_;
  st.last_error = last_error_;
  st.samples_dropped = queues_.totalDropped();
  st.received_per_s = static_cast<float>(received_rate_.ratePerSecond(now_mono_ns));
  st.fused_per_s = static_cast<float>(fused_rate_.ratePerSecond(now_mono_ns));
  st.latency_p50_ms = static_cast<float>(latency_.quantileMs(0.5));
  st.latency_p99_ms = static_cast<float>(latency_.quantileMs(0.99));
  st.chunks_resident = fuser_.grid().chunkCount();
  st.window_origin_x_m = window_.originX_m();
  st.window_origin_y_m = window_.originY_m();
  st.session_id = session_id_;
  st.map_update_sequence = world_update_sequence_;
  st.samples_fused_published = fused_published_;
  st.queue_depth = static_cast<uint32_t>(queues_.totalDepth());
  if (const ShardPartition* shard = fuser_.shard()) {
    st.shard_index = shard->options().shard_index;
    st.shard_count = shard->options().shard_count;
  }
  st.samples_foreign = fuser_.counters().foreign;
  st.histogram_bounds_ms.assign(LatencyHistogram::kBucketBoundsMs.begin(), LatencyHistogram::kBucketBoundsMs.end());
  const auto latency = latency_.cumulativeBuckets();
  st.latency_buckets.assign(latency.begin(), latency.end());
  st.latency_sum_ms = latency_.sumMs();
  st.latency_count = latency_.count();
  const LatencyHistogram& warp_ms = fuser_.warpTimesMs();
  const auto warp = warp_ms.cumulativeBuckets();
  st.warp_buckets.assign(warp.begin(), warp.end());
  st.warp_sum_ms = warp_ms.sumMs();
  st.warp_count = warp_ms.count();
  for (const std::string& id : reportedSensors()) {
    SensorStatReport s = statOf(id, now_mono_ns);
    st.sensors_stale += s.stale ? 1 : 0;
    sink_.publishSensorStatus(o_.fusion_id, st.stamp_ns, s);
    st.sensors.push_back(std::move(s));
  }
  sink_.publishFusionStatus(st);
}

FusionStats FusionService::stats() const {
  FusionStats s;
  for (const auto& [id, r] : sensors_) {
    const SensorQueueCounters* q = queues_.counters(id);
    auto fc = fuser_.sensors().find(id);
    FusionSensorStats& out = s.sensors[id];
    out.received = r.received;
    out.fused = fc == fuser_.sensors().end() ? 0 : fc->second.fused;
    out.dropped = q ? q->dropped : 0;
    out.rejected = r.rejected;
    out.source_gaps = r.source_gaps;
    out.not_delivered = r.not_delivered;
    out.foreign = fc == fuser_.sensors().end() ? 0 : fc->second.foreign;
    out.max_queue_depth = q ? q->max_depth : 0;
    out.overflow = ToString(queues_.policy(id));
  }
  s.received = received_;
  s.fused = fuser_.counters().fused;
  s.cells_updated = fuser_.counters().cells_updated;
  s.cells_warped = fuser_.counters().cells_warped;
  s.dropped = queues_.totalDropped();
  s.rejected = fuser_.counters().rejected + rejected_on_decode_ + rejected_identity_;
  s.identity_mismatch = rejected_identity_;
  if (const ShardPartition* shard = fuser_.shard()) {
    s.shard_index = shard->options().shard_index;
    s.shard_count = shard->options().shard_count;
  }
  s.received_foreign = fuser_.counters().foreign;
  s.delivery = ToString(o_.delivery);
  s.source_status_received = source_status_received_;
  s.source_status_rejected = source_status_rejected_;
  s.source_status_evicted = source_status_evicted_;
  s.vehicles = vehicles_.size();
  s.vehicle_tags_malformed = vehicle_tags_malformed_;
  s.vehicle_samples_refused = vehicle_samples_refused_;
  s.vehicle_writers_refused = vehicle_writers_refused_;
  s.latency_p50_ms = latency_.quantileMs(0.5);
  s.latency_p99_ms = latency_.quantileMs(0.99);
  s.latency_count = latency_.count();
  s.latency_max_ms_per_s = latency_max_per_s_;
  s.chunks_resident = fuser_.grid().chunkCount();
  s.chunks_evicted = fuser_.counters().chunks_evicted;
  s.maps_published = maps_published_;
  s.map_updates_published = map_updates_published_;
  s.world_update_samples = world_update_sequence_;
  s.world_update_chunks = world_update_chunks_;
  s.world_update_bytes = world_update_bytes_;
  s.loop_stages = loop_laps_.times();
  s.lane_stages = fuser_.laneStageTimes();
  s.warp_ms_p50 = fuser_.warpTimesMs().quantileMs(0.5);
  s.warp_ms_p99 = fuser_.warpTimesMs().quantileMs(0.99);
  s.warp_count = fuser_.warpTimesMs().count();
  s.threads_cpu = threads_cpu_;
  s.backend = std::string(fuser_.backend().name());
  s.grid_residence = fuser_.options().residence == GridResidence::kBackend ? "backend" : "host";
  s.resident_models = fuser_.counters().resident_models;
  s.resident_host_fallbacks = fuser_.counters().resident_host_fallbacks;
  s.resident_region_loads = fuser_.counters().resident_region_loads;
  s.resident_region_moves = fuser_.counters().resident_region_moves;
  s.resident_batch_failures = fuser_.counters().resident_batch_failures;
  s.resident_models_unread = fuser_.counters().resident_models_unread;
  s.lanes = fuser_.laneCount();
  return s;
}

}  // namespace tessera
