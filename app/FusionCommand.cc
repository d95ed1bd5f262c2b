// `tessera fusion`: subscribes to every sensor's models, fuses them into the world
// grid and publishes the changed chunks (tessera/grid, and their deltas on
// tessera/map_update for the gateway's world map), the rolling window around
// the vehicle for ROS 2 tools (rt/map, rt/map_updates), and its health
// (tessera/fusion_status, tessera/sensor_status). docs/fusion.md describes the
// service; the pure parts are in fusion/ (SensorQueues, SensorHealth, RateMeter,
// LatencyHistogram, RollingWindow, OccupancyRaster, GridFuser).
//
// One thread drains DDS, fuses and publishes, so the pure parts need no locks;
// the DDS liveliness listener (a DDS thread) only hands events over under a mutex.
// The loop fuses a batch (at most kMaxBatch samples, taken round-robin) between
// two drains: GridFuser::fuseBatch decodes and warps the batch's samples on its
// lanes (both cores) and adds them in order in this thread, so a sample waits in
// DDS for at most one batch.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <thread>

#include <fastdds/dds/core/LoanableSequence.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>

#include "GridPubSubTypes.h"
#include "MapUpdatePubSubTypes.h"
#include "Ros2OccupancyGridPubSubTypes.h"
#include "SensorModelPubSubTypes.h"
#include "StatusPubSubTypes.h"
#include "app/Commands.h"
#include "app/DdsCli.h"
#include "app/HeapPrefault.h"
#include "app/ShutdownSignal.h"
#include "dds/GridCodec.h"
#include "dds/KeyGuardedType.h"
#include "dds/MapUpdateCodec.h"
#include "dds/OccupancyGridCodec.h"
#include "dds/SensorModelCodec.h"
#include "fusion/CpuWarp.h"
#include "fusion/GridFuser.h"
#include "fusion/LatencyHistogram.h"
#include "fusion/OccupancyRaster.h"
#include "fusion/RateMeter.h"
#include "fusion/RollingWindow.h"
#include "fusion/SensorHealth.h"
#include "fusion/SensorQueues.h"
#include "fusion/WarpBackendFactory.h"

namespace tessera {

namespace {

// How fusion picks each sensor's overflow policy (fusion/SensorQueues.h).
enum class OverflowMode {
  // Every sensor starts lossless (back-pressure: a fast log replay is paced and
  // loses nothing). A sensor whose sequence numbers skip, i.e. that dropped a model
  // itself because its write() timed out (a live sensor, app/LaserCommand.cc), is
  // switched to newest-wins: from then on its writer never blocks again.
  kAuto,
  kNewestWins,    // every sensor newest-wins
  kBackPressure,  // every sensor lossless
};

struct FusionCliOptions {
  DdsOptions dds;
  GridFuserOptions fuser;
  SensorQueuesOptions queues;
  OverflowMode overflow = OverflowMode::kAuto;
  SensorHealthOptions health;
  RollingWindowOptions window;
  std::string backend = "cpu";  // mean 0.02 / max 1.4 against exact, ~2 ms a scan (docs/warp.md)
  int lanes = 0;                 // samples decoded and warped at once; 0: one per hardware thread (gl: 1)
  std::string follow_sensor;     // empty: the newest pose of any sensor
  double evict_radius_m = 100.0;  // 0: never evict (memory grows with the area seen)
  double publish_hz = 4.0;       // tessera/grid chunks and rt/map_updates
  double map_hz = 1.0;           // full rt/map
  double status_hz = 1.0;
  std::string map_frame = "map";
  std::string stats_json;        // written at exit (the benchmark reads it)
  std::string fusion_id = "fusion";
  // Heap faulted in at start (app/HeapPrefault.h): fusion's anonymous memory is about
  // 63 MB at 50 sensors (RssAnon, 2026-12-20). 0: none, malloc as glibc sets it.
  int prefault_mb = 64;
};

// A model as it waits for fusion: the wire form (a few KB; decoded only when fused).
struct QueuedModel {
  msg::SensorModel wire;
  int64_t received_ns = 0;
};

// Samples fused between two drains of DDS (fuseBatch): enough to keep two lanes busy
// and make the drain's cost per sample small, few enough that a sample arriving
// during a batch waits little (a batch is ~8 x 1.5 ms of one core at 50 sensors) and
// that the decoders' dense models stay small (2.4 MB each for a SICK scan).
constexpr size_t kMaxBatch = 8;

WriterKey KeyOf(const dds::InstanceHandle_t& h) {
  WriterKey k{};
  const eprosima::fastrtps::rtps::octet* p = h.value;
  std::copy(p, p + k.size(), k.begin());
  return k;
}

// DDS reports liveliness on its own thread: events are queued for the fusion loop.
class LivelinessListener final : public dds::DataReaderListener {
 public:
  struct Event {
    WriterKey writer;
    bool alive;
  };
  explicit LivelinessListener(dds::GuardCondition& wake) : wake_(wake) {}
  void on_liveliness_changed(dds::DataReader*, const dds::LivelinessChangedStatus& s) override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      // alive_count_change > 0: a writer started or reasserted; < 0: it lost its
      // liveliness or was deleted. Either way the writer is last_publication_handle.
      if (s.alive_count_change != 0) events_.push_back({KeyOf(s.last_publication_handle), s.alive_count_change > 0});
    }
    wake_.set_trigger_value(true);
  }
  std::vector<Event> take() {
    std::lock_guard<std::mutex> lock(mu_);
    return std::exchange(events_, {});
  }

 private:
  dds::GuardCondition& wake_;
  std::mutex mu_;
  std::vector<Event> events_;
};

// What fusion knows about one sensor beyond the fuser's counters.
struct SensorRecord {
  dds::InstanceHandle_t instance;
  uint64_t received = 0, rejected = 0, source_gaps = 0;
  uint64_t last_received_sequence = 0;
  int64_t last_received_ns = 0;
  RateMeter received_rate, fused_rate;
  std::optional<std::pair<bool, bool>> published_health;  // (stale, alive) last sent on tessera/sensor_status
};

using SensorModelSeq = dds::LoanableSequence<msg::SensorModel>;

class FusionService {
 public:
  FusionService(const FusionCliOptions& o, std::vector<std::unique_ptr<WarpBackend>> lanes)
      : o_(o),
        decoders_(kMaxBatch),
        fuser_(o.fuser, std::move(lanes)),
        queues_(o.queues, o.overflow == OverflowMode::kNewestWins ? OverflowPolicy::kNewestWins
                                                                   : OverflowPolicy::kBackPressure),
        health_(o.health),
        window_(o.window, o.fuser.cell_m) {
    // Own one element: take copies into it (no loans to return). Fast DDS appends
    // after the current length, so every take starts from length 0 (resetTake).
    take_seq_.length(1);
    take_infos_.length(1);
    resetTake();
  }

  void run(ShutdownSignal& shutdown);

 private:
  void setUp();
  void resetTake() {
    take_seq_.length(0);
    take_infos_.length(0);
  }
  void drain();
  void accept(msg::SensorModel& m, const dds::SampleInfo& info, int64_t now_wall, int64_t now_mono);
  // Takes up to `max` samples of one instance; returns how many it took.
  size_t takeInstance(const dds::InstanceHandle_t& h, size_t max, int64_t now_wall, int64_t now_mono);
  // Fuses up to kMaxBatch queued samples, taken round-robin; returns how many were
  // taken from the queues.
  size_t fuseBatch();
  void afterFuse(const std::string& id, const SensorModelSample& sample, const Status& st);
  void applyLiveliness();
  void publishGrid();
  void publishWorldUpdates(const std::vector<std::pair<ChunkKey, uint64_t>>& published, int64_t stamp_ns);
  void writeWorldUpdate(MapUpdate& u);
  void publishMap(int64_t stamp_ns);
  void publishStatus(int64_t now_mono);
  void checkHealth(int64_t now_mono);
  msg::SensorStat statOf(const std::string& id, int64_t now_mono);
  void writeStats() const;
  void fail(const Error& e) const { Fail("fusion", e); }

  const FusionCliOptions& o_;
  // One per batch slot, each reusing one dense model: no 2.4 MB allocation per sample.
  std::vector<SensorModelDecoder> decoders_;
  std::vector<SensorQueues<QueuedModel>::Popped> batch_;
  GridFuser fuser_;
  SensorQueues<QueuedModel> queues_;
  SensorHealth health_;
  RollingWindow window_;
  std::map<std::string, SensorRecord> sensors_;
  std::map<dds::InstanceHandle_t, std::string> instance_sensor_;
  RateMeter received_rate_, fused_rate_;
  LatencyHistogram latency_;
  static constexpr size_t kLatencySecondsKept = 3600;
  int64_t first_fused_mono_ns_ = 0;
  std::vector<double> latency_max_per_s_;
  uint64_t received_ = 0, rejected_on_decode_ = 0, chunks_published_ = 0, revision_ = 0, maps_published_ = 0,
           map_updates_published_ = 0;
  std::string last_error_;
  std::optional<Pose2> T_world_vehicle_;
  int64_t vehicle_stamp_ns_ = 0;
  bool window_moved_ = false;
  std::vector<int8_t> raster_;
  int64_t map_load_ns_ = 0;

  std::unique_ptr<DdsContext> ctx_;
  dds::GuardCondition wake_;
  std::unique_ptr<LivelinessListener> listener_;
  dds::DataReader* reader_ = nullptr;
  dds::DataWriter *grid_writer_ = nullptr, *status_writer_ = nullptr, *sensor_status_writer_ = nullptr,
                  *map_writer_ = nullptr, *map_update_writer_ = nullptr;
  SensorModelSeq take_seq_;
  dds::SampleInfoSeq take_infos_;
  msg::GridChunk chunk_msg_;
  // --- tessera/map_update (issue 5): world map deltas for the gateway ---
  MapDeltaTracker map_deltas_;  // what each chunk held at its last publication
  uint64_t session_id_ = 0;     // random per process: the gateway tells restarts apart
  uint64_t world_update_sequence_ = 0, world_update_bytes_ = 0, world_update_chunks_ = 0;
  uint64_t fused_published_ = 0;  // samples fused when publishGrid() last took the dirty chunks
  dds::DataWriter* world_update_writer_ = nullptr;
  msg::MapUpdate world_update_msg_;
  msg::MapUpdatePubSubType world_update_type_;  // serialized sizes for the stats
  nav_msgs::msg::dds_::OccupancyGrid_ map_msg_;
  map_msgs::msg::dds_::OccupancyGridUpdate_ update_msg_;
};

void FusionService::setUp() {
  auto ctx = DdsContext::Create(o_.dds);
  if (!ctx) fail(ctx.error());
  ctx_ = std::move(*ctx);
  auto reader = ctx_->createReader(TopicKind::kSensorModel, SensorModelTypeSupport());
  if (!reader) fail(reader.error());
  reader_ = *reader;
  listener_ = std::make_unique<LivelinessListener>(wake_);
  reader_->set_listener(listener_.get(), dds::StatusMask::liveliness_changed());
  auto writer = [&](TopicKind k, dds::TopicDataType* t) {
    auto w = ctx_->createWriter(k, dds::TypeSupport(t));
    if (!w) fail(w.error());
    return *w;
  };
  grid_writer_ = writer(TopicKind::kGrid, new msg::GridChunkPubSubType());
  status_writer_ = writer(TopicKind::kFusionStatus, new msg::FusionStatusPubSubType());
  sensor_status_writer_ = writer(TopicKind::kSensorStatus, new msg::SensorStatusPubSubType());
  map_writer_ = writer(TopicKind::kRos2Map, new nav_msgs::msg::dds_::OccupancyGrid_PubSubType());
  map_update_writer_ = writer(TopicKind::kRos2MapUpdates, new map_msgs::msg::dds_::OccupancyGridUpdate_PubSubType());
  world_update_writer_ = writer(TopicKind::kMapUpdate, new msg::MapUpdatePubSubType());
  std::random_device rd;
  while (session_id_ == 0) session_id_ = (static_cast<uint64_t>(rd()) << 32) ^ rd();
}

size_t FusionService::takeInstance(const dds::InstanceHandle_t& h, size_t max, int64_t now_wall, int64_t now_mono) {
  size_t taken = 0;
  while (taken < max) {
    ReturnCode_t rc;
    resetTake();
    try {
      rc = reader_->take_instance(take_seq_, take_infos_, 1, h);
    } catch (const std::exception&) {  // a payload the generated code cannot deserialize
      ++received_;
      ++rejected_on_decode_;
      last_error_ = "sensor model sample: payload could not be deserialized";
      ++taken;
      continue;
    }
    if (rc != ReturnCode_t::RETCODE_OK || take_seq_.length() == 0) break;
    accept(take_seq_[0], take_infos_[0], now_wall, now_mono);
    ++taken;
  }
  return taken;
}

void FusionService::drain() {
  const int64_t now_wall = NowNs(), now_mono = MonotonicNs();
  // Instances fusion has not looked at (a new sensor, or one that came back after
  // losing its writers): read one sample (not taken: its queue's room decides
  // below) to learn which sensor the instance is.
  dds::InstanceHandle_t prev = dds::HANDLE_NIL;
  for (size_t guard = 0; guard < 4096; ++guard) {
    ReturnCode_t rc;
    resetTake();
    try {
      rc = reader_->read_next_instance(take_seq_, take_infos_, 1, prev, dds::ANY_SAMPLE_STATE, dds::NEW_VIEW_STATE,
                                       dds::ANY_INSTANCE_STATE);
    } catch (const std::exception&) {
      // The instance's first sample cannot be deserialized: take it out (Fast DDS
      // drops a sample whose deserialization throws during a take), count it, and
      // look at the same instance again, so it does not hide the instances after it.
      ++received_;
      ++rejected_on_decode_;
      last_error_ = "sensor model sample: payload could not be deserialized";
      resetTake();
      try {
        (void)reader_->take_next_instance(take_seq_, take_infos_, 1, prev, dds::ANY_SAMPLE_STATE, dds::NEW_VIEW_STATE,
                                          dds::ANY_INSTANCE_STATE);
      } catch (const std::exception&) {
      }
      continue;
    }
    if (rc != ReturnCode_t::RETCODE_OK || take_seq_.length() == 0) break;
    prev = take_infos_[0].instance_handle;
    if (take_infos_[0].valid_data) instance_sensor_.emplace(prev, take_seq_[0].sensor_id().to_string());
  }
  // Known sensors: newest-wins ones are emptied (bounded per pass, for fairness);
  // back-pressure ones only up to their queue's room, the rest stays in DDS.
  constexpr size_t kNewestWinsPerPass = 256;
  for (const auto& [h, id] : instance_sensor_) {
    const size_t budget = queues_.policy(id) == OverflowPolicy::kNewestWins ? kNewestWinsPerPass : queues_.room(id);
    if (budget > 0) takeInstance(h, budget, now_wall, now_mono);
  }
}

void FusionService::accept(msg::SensorModel& m, const dds::SampleInfo& info, int64_t now_wall, int64_t now_mono) {
  if (!info.valid_data) {
    // An instance state change: the sensor's writers are gone (unregistered or
    // lost liveliness). Samples already queued are still fused.
    auto it = instance_sensor_.find(info.instance_handle);
    if (it != instance_sensor_.end() && info.instance_state != dds::ALIVE_INSTANCE_STATE)
      health_.onInstanceNotAlive(it->second);
    return;
  }
  ++received_;
  received_rate_.add(now_mono);
  const std::string id = m.sensor_id().to_string();
  instance_sensor_.emplace(info.instance_handle, id);
  SensorRecord& r = sensors_[id];
  r.instance = info.instance_handle;
  ++r.received;
  r.received_rate.add(now_mono);
  r.last_received_ns = now_wall;
  const uint64_t seq = m.sequence_number();
  // Reliable DDS delivers each writer's samples in order: a skip means the sensor
  // itself dropped models (its write timed out). Sequence 1 is a restart.
  if (r.last_received_sequence > 0 && seq > r.last_received_sequence + 1 && seq != 1) {
    r.source_gaps += seq - r.last_received_sequence - 1;
    if (o_.overflow == OverflowMode::kAuto && queues_.policy(id) == OverflowPolicy::kBackPressure) {
      queues_.setPolicy(id, OverflowPolicy::kNewestWins);
      std::fprintf(stderr, "tessera fusion: sensor '%s' drops models itself (sequence %llu after %llu): newest-wins\n",
                   id.c_str(), static_cast<unsigned long long>(seq),
                   static_cast<unsigned long long>(r.last_received_sequence));
    }
  }
  r.last_received_sequence = seq;
  health_.onSample(id, KeyOf(info.publication_handle), now_mono);
  QueuedModel q;
  q.wire = std::move(m);
  q.received_ns = now_wall;
  queues_.push(id, std::move(q));
}

size_t FusionService::fuseBatch() {
  batch_.clear();
  while (batch_.size() < kMaxBatch) {
    auto p = queues_.popRoundRobin();
    if (!p) break;
    batch_.push_back(std::move(*p));
  }
  if (batch_.empty()) return 0;
  // Decoding runs on the fuser's lanes, one decoder per slot; rejections and rates
  // are counted here, in order, as each sample reaches the grid.
  fuser_.fuseBatch(
      batch_.size(),
      [this](size_t i) -> Expected<const SensorModelSample*> {
        SensorModelDecoder& d = decoders_[i];
        if (Status st = d.decode(batch_[i].sample.wire); !st) return st.error();  // malformed on the wire
        return &d.sample();
      },
      [this](size_t i, const SensorModelSample* sample, const Status& st) {
        const std::string& id = batch_[i].sensor_id;
        if (sample == nullptr) {  // never reaches the grid
          ++rejected_on_decode_;
          ++sensors_[id].rejected;
          last_error_ = st.ok() ? std::string("sensor model sample: not decoded") : st.error().ToString();
          std::fprintf(stderr, "tessera fusion: rejected sample: %s\n", last_error_.c_str());
          return;
        }
        afterFuse(id, *sample, st);
      });
  return batch_.size();
}

void FusionService::afterFuse(const std::string& id, const SensorModelSample& sample, const Status& st) {
  SensorRecord& r = sensors_[id];
  if (!st) {
    ++r.rejected;
    last_error_ = st.error().ToString();
    std::fprintf(stderr, "tessera fusion: rejected sample: %s\n", last_error_.c_str());
    return;
  }
  const int64_t now_mono = MonotonicNs();
  r.fused_rate.add(now_mono);
  fused_rate_.add(now_mono);
  // Sensor stamp (wall clock, set just before its write) to the model in the grid.
  if (sample.stamp_ns > 0) {
    const double ms = static_cast<double>(NowNs() - sample.stamp_ns) * 1e-6;
    if (ms >= 0.0) {
      latency_.add(ms);
      // The worst latency of each second since the first fused sample (the stats
      // file's latency_max_ms_per_s): tells a cold-start tail from a stall later on.
      if (first_fused_mono_ns_ == 0) first_fused_mono_ns_ = now_mono;
      const size_t second = static_cast<size_t>((now_mono - first_fused_mono_ns_) / 1000000000);
      if (second < kLatencySecondsKept) {
        if (latency_max_per_s_.size() <= second) latency_max_per_s_.resize(second + 1, 0.0);
        latency_max_per_s_[second] = std::max(latency_max_per_s_[second], ms);
      }
    }
  }
  if ((o_.follow_sensor.empty() || o_.follow_sensor == id) && sample.stamp_ns >= vehicle_stamp_ns_) {
    T_world_vehicle_ = sample.T_world_vehicle;
    vehicle_stamp_ns_ = sample.stamp_ns;
    if (window_.follow(T_world_vehicle_->x_m, T_world_vehicle_->y_m) == WindowChange::kMoved) window_moved_ = true;
  }
}

void FusionService::applyLiveliness() {
  for (const auto& e : listener_->take()) health_.onLiveliness(e.writer, e.alive);
}

void FusionService::publishGrid() {
  const int64_t stamp = NowNs();
  const std::vector<ChunkKey> dirty = fuser_.grid().takeDirty();
  fused_published_ = fuser_.counters().fused;  // every change they made is in `dirty`
  std::vector<std::pair<ChunkKey, uint64_t>> published;  // with their grid revision
  published.reserve(dirty.size());
  for (const ChunkKey& key : dirty) {
    EncodeGridChunk(key, *fuser_.grid().findChunk(key), fuser_.grid().cellSize(), ++revision_, stamp, chunk_msg_);
    if (grid_writer_->write(&chunk_msg_)) ++chunks_published_;
    published.emplace_back(key, revision_);
  }
  publishWorldUpdates(published, stamp);
  if (window_.placed()) {
    if (window_moved_ || raster_.empty()) {
      raster_ = RasterizeOccupancy(fuser_.grid(), window_.bounds());
      map_load_ns_ = stamp;
      publishMap(stamp);  // updates are offsets into this geometry
      window_moved_ = false;
    } else {
      for (const ChunkKey& key : dirty) {
        bool changed = false;
        const RasterRect r = UpdateRasterChunk(fuser_.grid(), window_.bounds(), key, raster_, &changed);
        if (!changed) continue;
        EncodeOccupancyGridUpdate(CropRaster(raster_, window_.widthCells(), r), r.x, r.y, r.width, r.height, stamp,
                                  o_.map_frame, update_msg_);
        if (map_update_writer_->write(&update_msg_)) ++map_updates_published_;
      }
    }
  }
  // Chunks far from the vehicle are published and the gateway keeps them: drop
  // them here and in the writer's transient-local history, so memory stays bounded.
  if (o_.evict_radius_m > 0.0 && T_world_vehicle_) {
    const size_t min_evictable = std::max<size_t>(16, fuser_.grid().chunkCount() / 10);  // amortise the rebuild
    for (const ChunkKey& k : fuser_.evictChunksFarFrom(T_world_vehicle_->x_m, T_world_vehicle_->y_m, o_.evict_radius_m,
                                                       min_evictable)) {
      chunk_msg_.cx(k.cx);
      chunk_msg_.cy(k.cy);
      grid_writer_->unregister_instance(&chunk_msg_, dds::HANDLE_NIL);
      map_deltas_.forget(k);  // seen again later, it is published from unknown (docs/persistence.md)
    }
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
  EncodeMapUpdate(u, world_update_msg_);
  world_update_chunks_ += u.chunks.size();
  world_update_bytes_ += world_update_type_.getSerializedSizeProvider(&world_update_msg_)();
  // Reliable, keep last: write() does not block on a slow gateway; a gateway that
  // falls more than the history behind sees a sequence gap (counted there).
  if (!world_update_writer_->write(&world_update_msg_)) {
    last_error_ = "tessera/map_update: write failed for sequence " + std::to_string(u.sequence);
    std::fprintf(stderr, "tessera fusion: %s\n", last_error_.c_str());
  }
  u.chunks.clear();
}

void FusionService::publishMap(int64_t stamp_ns) {
  if (!window_.placed()) return;
  OccupancyGridGeometry g;
  g.origin_x_m = window_.originX_m();
  g.origin_y_m = window_.originY_m();
  g.cell_m = window_.cellSize();
  g.width_cells = static_cast<uint32_t>(window_.widthCells());
  g.height_cells = static_cast<uint32_t>(window_.heightCells());
  EncodeOccupancyGrid(raster_, g, stamp_ns, map_load_ns_, o_.map_frame, map_msg_);
  if (map_writer_->write(&map_msg_)) ++maps_published_;
}

msg::SensorStat FusionService::statOf(const std::string& id, int64_t now_mono) {
  msg::SensorStat s;
  SensorRecord& r = sensors_[id];
  s.sensor_id(id.substr(0, 64));
  auto fc = fuser_.sensors().find(id);
  if (fc != fuser_.sensors().end()) {
    s.samples_fused(fc->second.fused);
    s.last_sequence(fc->second.last_sequence);
    s.last_stamp_ns(fc->second.last_stamp_ns);
  }
  s.last_received_ns(r.last_received_ns);
  s.stale(health_.stale(id, now_mono));
  s.alive(health_.alive(id));
  s.samples_received(r.received);
  s.samples_rejected(r.rejected);
  s.source_gaps(r.source_gaps);
  s.received_per_s(static_cast<float>(r.received_rate.ratePerSecond(now_mono)));
  s.fused_per_s(static_cast<float>(r.fused_rate.ratePerSecond(now_mono)));
  if (const SensorQueueCounters* q = queues_.counters(id)) {
    s.samples_dropped(q->dropped);
    s.queue_depth(static_cast<uint16_t>(q->depth));
  }
  s.overflow(ToString(queues_.policy(id)));
  return s;
}

void FusionService::checkHealth(int64_t now_mono) {
  msg::SensorStatus m;
  m.fusion_id(o_.fusion_id.substr(0, 64));
  for (auto& [id, r] : sensors_) {
    if (const SensorQueueCounters* q = queues_.counters(id); q != nullptr && q->depth > 0) health_.onBacklog(id, now_mono);
    const bool stale = health_.stale(id, now_mono), alive = health_.alive(id);
    if (r.published_health == std::make_pair(stale, alive)) continue;
    if (!r.published_health || r.published_health->first != stale)
      std::fprintf(stderr, "tessera fusion: sensor '%s' is %s\n", id.c_str(),
                   stale ? (std::string("stale: ") + ToString(health_.staleReason(id, now_mono))).c_str() : "live");
    r.published_health = std::make_pair(stale, alive);
    m.sensor_id(id.substr(0, 64));
    m.stamp_ns(NowNs());
    m.stat(statOf(id, now_mono));
    sensor_status_writer_->write(&m);
  }
}

void FusionService::publishStatus(int64_t now_mono) {
  msg::FusionStatus st;
  st.fusion_id(o_.fusion_id.substr(0, 64));
  st.stamp_ns(NowNs());
  st.samples_received(received_);
  st.samples_fused(fuser_.counters().fused);
  st.samples_rejected(fuser_.counters().rejected + rejected_on_decode_);
  st.chunks_published(chunks_published_);
  st.last_error(last_error_.substr(0, 255));
  st.samples_dropped(queues_.totalDropped());
  st.received_per_s(static_cast<float>(received_rate_.ratePerSecond(now_mono)));
  st.fused_per_s(static_cast<float>(fused_rate_.ratePerSecond(now_mono)));
  st.latency_p50_ms(static_cast<float>(latency_.quantileMs(0.5)));
  st.latency_p99_ms(static_cast<float>(latency_.quantileMs(0.99)));
  st.chunks_resident(fuser_.grid().chunkCount());
  st.window_origin_x_m(window_.originX_m());
  st.window_origin_y_m(window_.originY_m());
  st.session_id(session_id_);
  st.map_update_sequence(world_update_sequence_);
  st.samples_fused_published(fused_published_);
  msg::SensorStatus per;
  per.fusion_id(o_.fusion_id.substr(0, 64));
  per.stamp_ns(st.stamp_ns());
  uint32_t stale = 0;
  for (const auto& [id, r] : sensors_) {
    msg::SensorStat s = statOf(id, now_mono);
    stale += s.stale() ? 1 : 0;
    st.sensors().push_back(s);
    per.sensor_id(id.substr(0, 64));
    per.stat(s);
    sensor_status_writer_->write(&per);
  }
  st.sensors_stale(stale);
  status_writer_->write(&st);
}

void FusionService::writeStats() const {
  if (o_.stats_json.empty()) return;
  nlohmann::json sensors = nlohmann::json::object();
  for (const auto& [id, r] : sensors_) {
    const SensorQueueCounters* q = queues_.counters(id);
    auto fc = fuser_.sensors().find(id);
    sensors[id] = {{"received", r.received},
                   {"fused", fc == fuser_.sensors().end() ? 0 : fc->second.fused},
                   {"dropped", q ? q->dropped : 0},
                   {"rejected", r.rejected},
                   {"source_gaps", r.source_gaps},
                   {"max_queue_depth", q ? q->max_depth : 0},
                   {"overflow", ToString(queues_.policy(id))}};
  }
  const nlohmann::json j = {{"received", received_},
                            {"fused", fuser_.counters().fused},
                            {"cells_updated", fuser_.counters().cells_updated},
                            {"dropped", queues_.totalDropped()},
                            {"rejected", fuser_.counters().rejected + rejected_on_decode_},
                            {"latency_ms", {{"p50", latency_.quantileMs(0.5)}, {"p99", latency_.quantileMs(0.99)},
                                            {"count", latency_.count()}}},
                            {"latency_max_ms_per_s", latency_max_per_s_},
                            {"chunks_resident", fuser_.grid().chunkCount()},
                            {"chunks_evicted", fuser_.counters().chunks_evicted},
                            {"maps_published", maps_published_},
                            {"map_updates_published", map_updates_published_},
                            {"world_map_updates", {{"samples", world_update_sequence_},
                                                   {"chunks", world_update_chunks_},
                                                   {"serialized_bytes", world_update_bytes_}}},
                            {"backend", std::string(fuser_.backend().name())},
                            {"lanes", fuser_.laneCount()},
                            {"sensors", sensors}};
  std::ofstream(o_.stats_json) << j.dump(2) << "\n";
}

void FusionService::run(ShutdownSignal& shutdown) {
  setUp();
  dds::GuardCondition stop;
  const ShutdownSignal::Registration on_shutdown = shutdown.onShutdown([&stop] { stop.set_trigger_value(true); });
  dds::WaitSet waitset;
  reader_->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
  waitset.attach_condition(reader_->get_statuscondition());
  waitset.attach_condition(stop);
  waitset.attach_condition(wake_);

  const int64_t publish_period_ns = static_cast<int64_t>(1e9 / o_.publish_hz);
  const int64_t map_period_ns = static_cast<int64_t>(1e9 / o_.map_hz);
  const int64_t status_period_ns = static_cast<int64_t>(1e9 / o_.status_hz);
  constexpr int64_t kHealthPeriodNs = 50 * 1000 * 1000;  // stale flags go out within 50 ms of the cause
  int64_t next_publish = MonotonicNs() + publish_period_ns, next_map = MonotonicNs() + map_period_ns,
          next_status = MonotonicNs(), next_health = MonotonicNs();
  std::fprintf(stderr,
               "tessera fusion: domain %d, cell %.3f m, clamp ±%.1f, backend %s x %d lanes, queue %d/%d per sensor, window %.0f x %.0f m\n",
               o_.dds.domain_id, o_.fuser.cell_m, o_.fuser.clamp_log_odds, std::string(fuser_.backend().name()).c_str(),
               fuser_.laneCount(),
               o_.queues.capacity_per_sensor, o_.queues.newest_wins_capacity, o_.window.width_m, o_.window.height_m);

  while (!shutdown.requested()) {
    const int64_t now = MonotonicNs();
    if (queues_.totalDepth() == 0) {
      const int64_t next = std::min({next_publish, next_map, next_status, next_health});
      const int64_t wait_ns = std::clamp<int64_t>(next - now, 0, 100 * 1000 * 1000);
      dds::ConditionSeq active;
      waitset.wait(active, eprosima::fastrtps::Duration_t(0, static_cast<uint32_t>(wait_ns)));
      wake_.set_trigger_value(false);
    }
    applyLiveliness();
    drain();
    fuseBatch();
    const int64_t t = MonotonicNs();
    if (t >= next_publish) {
      next_publish = t + publish_period_ns;
      publishGrid();
    }
    if (t >= next_map) {
      next_map = t + map_period_ns;
      publishMap(NowNs());
    }
    if (t >= next_health) {
      next_health = t + kHealthPeriodNs;
      checkHealth(t);
    }
    if (t >= next_status) {
      next_status = t + status_period_ns;
      publishStatus(t);
    }
  }
  // What is queued is fused and published before going (bounded: N x capacity).
  while (fuseBatch() > 0) {
  }
  publishGrid();
  publishMap(NowNs());
  publishStatus(MonotonicNs());
  writeStats();
  reader_->set_listener(nullptr);
  std::fprintf(stderr, "tessera fusion: stopping (received %llu, fused %llu, rejected %llu, dropped %llu)\n",
               static_cast<unsigned long long>(received_), static_cast<unsigned long long>(fuser_.counters().fused),
               static_cast<unsigned long long>(fuser_.counters().rejected + rejected_on_decode_),
               static_cast<unsigned long long>(queues_.totalDropped()));
}

void RunFusion(const FusionCliOptions& o, ShutdownSignal& shutdown) {
  const char* role = "fusion";
  // First, before the DDS and lane threads exist (they would get malloc arenas of
  // their own, not faulted in). Only latency depends on it: where malloc is not
  // glibc's (ASan's allocator refuses mallopt) fusion says so and goes on without.
  if (auto prefault = PrefaultHeap(static_cast<size_t>(o.prefault_mb) << 20); !prefault)
    std::fprintf(stderr, "tessera fusion: no heap prefault: %s\n", prefault.error().ToString().c_str());
  else if (prefault->bytes > 0)
    std::fprintf(stderr, "tessera fusion: heap prefault: %zu MB in %.2f s (%ld page faults)\n", prefault->bytes >> 20,
                 prefault->seconds, prefault->minor_faults);
  if (auto s = o.fuser.validate(); !s) Fail(role, s.error());
  if (auto s = o.queues.validate(); !s) Fail(role, s.error());
  if (auto s = o.health.validate(); !s) Fail(role, s.error());
  if (auto s = o.window.validate(o.fuser.cell_m); !s) Fail(role, s.error());
  auto kind = ParseWarpBackendKind(o.backend);
  if (!kind) Fail(role, kind.error());
  // Lanes (GridFuser::fuseBatch): one backend each. gl has one context, bound to
  // the fusing thread: one lane. cpu lanes warp on one thread each, since the lanes
  // already fill the cores (its results do not depend on its thread count).
  const int hw = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const int lanes = *kind == WarpBackendKind::kGl ? 1 : (o.lanes > 0 ? o.lanes : hw);
  std::vector<std::unique_ptr<WarpBackend>> backends;
  for (int i = 0; i < lanes; ++i) {
    if (*kind == WarpBackendKind::kCpu && lanes > 1) {
      CpuWarpOptions co;
      co.thread_count = 1;
      backends.push_back(std::make_unique<CpuWarp>(co));
      continue;
    }
    auto backend = MakeWarpBackend(*kind);
    if (!backend) Fail(role, backend.error());
    backends.push_back(std::move(*backend));
  }
  FusionService service(o, std::move(backends));
  service.run(shutdown);
}

}  // namespace

void AddFusionCommand(CLI::App& app, ShutdownSignal& shutdown) {
  auto o = std::make_shared<FusionCliOptions>();
  CLI::App* cmd = app.add_subcommand("fusion", "Fuse every sensor's models into the world grid");
  AddDdsOptions(*cmd, o->dds);
  cmd->add_option("--cell-m", o->fuser.cell_m, "grid cell size (m)");
  cmd->add_option("--clamp", o->fuser.clamp_log_odds, "log-odds clamp |L| (paper 002: 7)");
  cmd->add_option("--safety-radius-m", o->fuser.safety_radius_m,
                  "cells this close to a sensor take the worst-case occupancy (m; 0: off)");
  cmd->add_option("--backend", o->backend, "warp backend: exact, sampling, line, cpu or gl");
  cmd->add_option("--lanes", o->lanes,
                  "samples decoded and warped at once, one per thread (0: one per hardware thread; gl: always 1)")
      ->check(CLI::Range(0, 64));
  cmd->add_option("--publish-hz", o->publish_hz, "rate of grid chunk and rt/map_updates publication (Hz)")
      ->check(CLI::Range(0.1, 100.0));
  cmd->add_option("--map-hz", o->map_hz, "rate of full rt/map publication (Hz)")->check(CLI::Range(0.01, 100.0));
  cmd->add_option("--status-hz", o->status_hz, "rate of fusion and sensor status publication (Hz)")
      ->check(CLI::Range(0.1, 100.0));
  cmd->add_option("--queue", o->queues.capacity_per_sensor, "samples queued in fusion per back-pressure sensor");
  cmd->add_option("--queue-newest-wins", o->queues.newest_wins_capacity,
                  "samples queued in fusion per newest-wins sensor (older ones are dropped)");
  cmd->add_option("--overflow", o->overflow,
                  "auto (lossless until a sensor drops models itself, then newest-wins), newest-wins or back-pressure")
      ->transform(CLI::CheckedTransformer(std::map<std::string, OverflowMode>{{"auto", OverflowMode::kAuto},
                                                                              {"newest-wins", OverflowMode::kNewestWins},
                                                                              {"back-pressure", OverflowMode::kBackPressure}}));
  cmd->add_option("--stale-after-s", o->health.silence_stale_s, "a sensor silent this long is stale (s)");
  cmd->add_option("--window-m", o->window.width_m, "rolling window width along x (m)");
  cmd->add_option("--window-height-m", o->window.height_m, "rolling window height along y (m)");
  cmd->add_option("--window-step-cells", o->window.shift_step_cells, "the window moves in steps of this many cells");
  cmd->add_option("--follow", o->follow_sensor, "the window follows this sensor's vehicle pose (default: any, newest)");
  cmd->add_option("--evict-radius-m", o->evict_radius_m,
                  "published chunks farther than this from the vehicle leave fusion's memory (m; 0: never)")
      ->check(CLI::Range(0.0, 1e6));
  cmd->add_option("--map-frame", o->map_frame, "frame_id of rt/map");
  cmd->add_option("--prefault-mb", o->prefault_mb,
                  "heap faulted in at start, so the first samples do not pay first-touch page faults (MB; 0: none)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--stats-json", o->stats_json, "write counters and latency percentiles here at exit");
  cmd->callback([o, &shutdown] { RunFusion(*o, shutdown); });
}

}  // namespace tessera
