#pragma once
// The fusion service without DDS: models arrive per sensor (FusionService::accept,
// fed by the drain of an adapter such as dds/FusionNode.h), wait in per-sensor queues
// (fusion/SensorQueues.h), are fused a batch at a time into the world grid
// (GridFuser), and what changed goes to a FusionSink: grid chunks with their deltas,
// the rolling window for ROS 2 tools, and the service's health. docs/fusion.md
// describes the service.
//
// One thread accepts, fuses and publishes, so nothing here takes a lock. A batch is
// at most max_batch samples, taken round-robin from the queues: GridFuser::fuseBatch
// decodes and warps them on its lanes and adds them in order on this thread, so a
// sample waits behind at most one batch before the next drain.
#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/Expected.h"
#include "core/MapUpdate.h"
#include "fusion/FusionClock.h"
#include "fusion/FusionModelDecoder.h"
#include "fusion/FusionSink.h"
#include "fusion/FusionStats.h"
#include "fusion/FusionStatusReport.h"
#include "fusion/GridFuser.h"
#include "fusion/LatencyHistogram.h"
#include "fusion/RateMeter.h"
#include "fusion/RejectReason.h"
#include "fusion/RollingWindow.h"
#include "fusion/SensorHealth.h"
#include "fusion/SensorQueues.h"
#include "fusion/StageTimes.h"

namespace tessera {

// tessera/map_update: fusion writes at most this many chunks per sample (a
// publication with more is split into several samples, each with its own sequence
// number; dds/MapUpdateCodec.h's limits allow more).
inline constexpr size_t kMaxChunksPerMapUpdate = 64;

// How fusion picks each sensor's overflow policy (fusion/SensorQueues.h).
enum class OverflowMode {
  // Every sensor starts lossless (back-pressure: a fast log replay is paced and
  // loses nothing). A sensor whose sequence numbers skip, i.e. that dropped a model
  // itself because its write() timed out (a live sensor, dds/SensorModelPublisher.cc), is
  // switched to newest-wins: from then on its writer never blocks again.
  kAuto,
  kNewestWins,    // every sensor newest-wins
  kBackPressure,  // every sensor lossless
};

// Which of the sensors' models the transport delivers to this fusion process.
enum class ModelDelivery {
  // Every model every sensor writes: a sequence number that skips is a model the
  // sensor dropped itself, and a sensor whose models stop is silent.
  kEvery,
  // A fusion shard's (GridFuserOptions::shard): only the models that can touch its
  // chunks (dds/ShardModelFilter.h), plus each sensor's first. Skipped sequence
  // numbers are mostly other shards' models (counted as not delivered, never as
  // source gaps, and never a reason to switch the sensor to newest-wins), and a
  // sensor whose tessera/source_status still counts published models is not silent
  // (SensorHealth::onProgress).
  kShardFiltered,
};
const char* ToString(ModelDelivery d);

struct FusionServiceOptions {
  GridFuserOptions fuser;
  ModelDelivery delivery = ModelDelivery::kEvery;
  SensorQueuesOptions queues;
  OverflowMode overflow = OverflowMode::kAuto;
  SensorHealthOptions health;
  RollingWindowOptions window;
  std::string follow_sensor;      // empty: the window follows the newest pose of any sensor
  double evict_radius_m = 100.0;  // 0: never evict (memory grows with the area seen)
  // Eviction keeps what is within evict_radius_m of any vehicle fusion hears: of the
  // last pose of every sensor heard within this long. A sensor silent for longer (its
  // vehicle parked or gone) no longer holds its area in memory; the gateway keeps it.
  double evict_anchor_idle_s = 60.0;
  double publish_hz = 4.0;        // grid chunks, their deltas and rt/map_updates
  double map_hz = 1.0;            // the full rt/map
  double status_hz = 1.0;
  std::string fusion_id = "fusion";
  // Samples fused between two drains (FusionService::kDefaultMaxBatch says why 8): on
  // a GPU-resident grid one submission. Each costs the decoder a dense model of memory
  // (megabytes); the decoder must have this many slots. 1..kMaxBatchLimit.
  size_t max_batch = 8;
  // The fuser's, the queues', the health's and the window's, in that order.
  Status validate() const;
};

class FusionService {
 public:
  // Samples fused between two drains by default: enough to keep the lanes busy and make
  // the drain's cost per sample small, few enough that a sample arriving during a batch
  // waits little and that the decoders' dense models stay few (docs/fusion.md). A GPU
  // takes larger batches (FusionServiceOptions::max_batch), up to the limit.
  static constexpr size_t kDefaultMaxBatch = 8;
  static constexpr size_t kMaxBatchLimit = 64;
  // Samples a drain takes at most from one newest-wins sensor (fairness).
  static constexpr size_t kNewestWinsPerPass = 256;

  // The options must be valid (validate()); decoder and sink must outlive the service.
  FusionService(FusionServiceOptions options, std::vector<std::unique_ptr<WarpBackend>> lanes,
                FusionModelDecoder& decoder, FusionSink& sink, FusionClock clock = FusionClock::System());

  // --- what the drain hands over ---
  // How many samples the drain may take from this sensor now: its queue's room
  // (back-pressure: the rest stays with the transport, whose writer then blocks) or
  // kNewestWinsPerPass (newest-wins: emptied, the oldest dropped here).
  size_t takeBudget(const std::string& sensor_id) const;
  // A model received at now_wall_ns from `writer`. Reliable transports deliver each
  // writer's models in order, so a sequence number that skips means the sensor
  // dropped models itself (counted as source gaps; under OverflowMode::kAuto the
  // sensor becomes newest-wins). Sequence 1 is a restart, not a gap.
  void accept(const std::string& sensor_id, uint64_t sequence, const WriterKey& writer,
              std::unique_ptr<EncodedModel> wire, int64_t now_wall_ns, int64_t now_mono_ns);
  // A sample that could not be read at all (its payload did not deserialize).
  void rejectUnreadable(const std::string& reason);
  // A sample whose sensor_id is not the one its writer's identity may write (DDS
  // Security, dds/SensorIdentity.h): counted as rejected and as an identity
  // mismatch, never as a sample of the sensor it claims (no record is made for it).
  void rejectIdentity(const std::string& reason);
  uint64_t identityMismatches() const { return rejected_identity_; }
  // A sensor process's tessera/source_status (idl/SourceStatus.idl), received at
  // status.received_ns. The newest one of each sensor is reported with the sensor
  // (SensorStatReport::source), also for a sensor that never sent a model. Refused
  // and counted: an empty or over-long id, a negative or non-finite transform age.
  // At most kMaxSourceSensors sensors are kept: a new one beyond that replaces the
  // one heard from longest ago (counted as evicted), so a flood of ids cannot grow
  // fusion's memory.
  void onSourceStatus(const std::string& sensor_id, SourceStatusReport status);
  // The instance bound of fusion's per-sensor DDS readers (dds/DdsContext.cc).
  static constexpr size_t kMaxSourceSensors = 4096;
  void onInstanceNotAlive(const std::string& sensor_id) { health_.onInstanceNotAlive(sensor_id); }
  void onLiveliness(const WriterKey& writer, bool alive) { health_.onLiveliness(writer, alive); }

  // --- vehicles (core/VehicleName.h) ---
  // A tessera/sensor_model writer's USER_DATA as discovery announced it (also after a
  // QoS change): "tessera.vehicle=NAME" ties the writer's models from then on to
  // vehicle NAME; anything else ties it to none, and a tessera.vehicle= with a bad
  // name is counted (vehicleTagsMalformed). The adapter hands these over before it
  // drains the models, so a writer's first model already knows its vehicle.
  void onWriterUserData(const WriterKey& writer, std::string_view user_data);
  // The writer left. Its models may still wait in the reader, so its vehicle is kept
  // until kRemovedWritersKept writers have left after it.
  void onWriterRemoved(const WriterKey& writer);
  // Every vehicle fused gets a window of its own (FusionServiceOptions::window),
  // following the newest pose of its sensors' models, published as
  // rt/<vehicle>/map and rt/<vehicle>/map_updates beside rt/map (FusionSink). At most
  // kMaxVehicles: the models of a vehicle beyond that are fused, but it gets no window
  // (counted as vehicleSamplesRefused, said once in the log).
  static constexpr size_t kMaxVehicles = 64;
  static constexpr size_t kMaxVehicleWriters = 4096;   // writers tied to a vehicle at once
  static constexpr size_t kRemovedWritersKept = 1024;
  // The window of `vehicle`; null if none was made (not heard yet, or refused).
  const RollingWindow* vehicleWindow(const std::string& vehicle) const;
  size_t vehicleCount() const { return vehicles_.size(); }
  uint64_t vehicleTagsMalformed() const { return vehicle_tags_malformed_; }
  uint64_t vehicleSamplesRefused() const { return vehicle_samples_refused_; }
  uint64_t vehicleWritersRefused() const { return vehicle_writers_refused_; }

  // --- the loop ---
  // Fuses up to max_batch queued samples, taken round-robin; returns how many were
  // taken from the queues.
  size_t fuseBatch();
  size_t queued() const { return queues_.totalDepth(); }
  // Starts the publication periods (the first status and health check are due now)
  // and the loop thread's stage times. On the loop thread.
  void start(int64_t now_mono_ns);
  // The earliest time (monotonic) at which publishDue() has something to do.
  int64_t nextDueNs() const;
  // Publishes whatever is due at now_mono_ns: grid chunks and their deltas, rt/map,
  // health changes (within kHealthPeriodNs of their cause), status.
  void publishDue(int64_t now_mono_ns);
  // At shutdown: fuses what is queued (bounded: sensors x capacity) and publishes it,
  // then reads the CPU time of its threads since start() (stats()'s threads_cpu, over
  // the same span as the stage times). On the loop thread.
  void finish();
  // Charges the loop thread's time since its previous lap to `stage` (the adapter's
  // own stages: the wait, the DDS take). Stage times are real monotonic time, also
  // under a test's FusionClock.
  void lap(FusionStage stage) { loop_laps_.lap(stage, MonotonicClockNs()); }

  // --- the publications, one by one ---
  // The fuser's pending read-back (a GPU-resident grid) into the WorldGrid; a failure noted.
  void syncGrid();
  void publishGrid();
  void publishMap(int64_t stamp_ns);
  void checkHealth(int64_t now_mono_ns);
  void publishStatus(int64_t now_mono_ns);

  FusionStats stats() const;
  const FusionServiceOptions& options() const { return o_; }
  const GridFuser& fuser() const { return fuser_; }
  const FusionClock& clock() const { return clock_; }
  OverflowPolicy policy(const std::string& sensor_id) const { return queues_.policy(sensor_id); }
  uint64_t sessionId() const { return session_id_; }
  const std::string& lastError() const { return last_error_; }

  static constexpr int64_t kHealthPeriodNs = 50 * 1000 * 1000;

 private:
  // What fusion knows about one sensor beyond the fuser's counters.
  struct SensorRecord {
    uint64_t received = 0, rejected = 0, source_gaps = 0;
    uint64_t not_delivered = 0;  // ModelDelivery::kShardFiltered: sequence numbers skipped
    std::array<uint64_t, kRejectReasons> rejected_by_reason{};  // sums to `rejected`
    // The fuser's out_of_order + bad_stamp for this sensor at its last rejection:
    // a rejection that moved them broke the sequence or stamp rules.
    uint64_t order_rule_rejections_seen = 0;
    uint64_t last_received_sequence = 0;
    int64_t last_received_ns = 0;
    RateMeter received_rate, fused_rate;
    std::optional<std::pair<bool, bool>> published_health;  // (stale, alive) last published
    // The last fused sample's poses and geometry, as it came: composed into
    // T_world_sensor and a field of view only when a status is reported.
    bool pose_known = false;
    int64_t pose_mono_ns = 0;  // when the pose below arrived
    Pose2 T_world_vehicle, T_vehicle_sensor;
    BeamGeometry beams;
    double max_range_m = 0.0;
  };
  struct Queued {
    std::unique_ptr<EncodedModel> wire;
    int64_t received_ns = 0;
    std::string vehicle;  // its writer's at accept(); empty: none
  };
  // One vehicle's window and the raster last published of it.
  struct VehicleWindow {
    VehicleWindow(const RollingWindowOptions& o, double cell_m) : window(o, cell_m) {}
    RollingWindow window;
    std::vector<int8_t> raster;
    bool moved = false;
    bool open = false;  // its writers were made (FusionSink::openVehicleWindow)
    int64_t pose_stamp_ns = 0;
    int64_t map_load_ns = 0;
  };

  void afterFuse(const std::string& id, const std::string& vehicle, const SensorModelSample& sample,
                 const Status& st);
  void followVehicle(const std::string& vehicle, const SensorModelSample& sample);
  // Brings a window's raster up to date with the chunks just published: the whole
  // window after a move (or the first time: updates are offsets into its geometry),
  // else one update per changed chunk. Returns the updates published.
  uint64_t refreshWindow(const RollingWindow& window, std::vector<int8_t>& raster, bool& moved, int64_t& map_load_ns,
                         const std::vector<ChunkKey>& dirty, int64_t stamp_ns, const std::function<void()>& publish_map,
                         const std::function<bool(const std::vector<int8_t>&, const RasterRect&)>& publish_update);
  void countRejection(SensorRecord& r, RejectReason reason);
  void recordLatency(int64_t stamp_ns, int64_t now_mono_ns);
  void publishWorldUpdates(const std::vector<std::pair<ChunkKey, uint64_t>>& published, int64_t stamp_ns);
  void writeWorldUpdate(MapUpdate& u);
  void evictFarChunks();
  SensorStatReport statOf(const std::string& id, int64_t now_mono_ns) const;
  // Every sensor reported, each once, in id order: those that sent models and those
  // known only by their source status.
  std::vector<std::string> reportedSensors() const;
  void reject(const std::string& error);

  FusionServiceOptions o_;
  FusionModelDecoder& decoder_;
  FusionSink& sink_;
  FusionClock clock_;
  std::vector<SensorQueues<Queued>::Popped> batch_;
  GridFuser fuser_;
  SensorQueues<Queued> queues_;
  SensorHealth health_;
  RollingWindow window_;
  std::map<std::string, SensorRecord> sensors_;
  std::map<std::string, SourceStatusReport> sources_;  // newest tessera/source_status per sensor
  uint64_t source_status_received_ = 0, source_status_rejected_ = 0, source_status_evicted_ = 0;
  RateMeter received_rate_, fused_rate_;
  LatencyHistogram latency_;
  static constexpr size_t kLatencySecondsKept = 3600;
  int64_t first_fused_mono_ns_ = 0;
  std::vector<double> latency_max_per_s_;
  uint64_t received_ = 0, rejected_on_decode_ = 0, chunks_published_ = 0, revision_ = 0, maps_published_ = 0,
           map_updates_published_ = 0, rejected_identity_ = 0;
  std::string last_error_;
  std::optional<Pose2> T_world_vehicle_;
  std::vector<GridFuser::EvictAnchor> evict_anchors_;  // evictFarChunks()'s, kept for its capacity
  int64_t vehicle_stamp_ns_ = 0;
  bool window_moved_ = false;
  std::vector<int8_t> raster_;
  int64_t map_load_ns_ = 0;
  std::map<WriterKey, std::string> writer_vehicle_;
  std::deque<WriterKey> removed_writers_;  // oldest first, at most kRemovedWritersKept
  std::map<std::string, VehicleWindow> vehicles_;
  uint64_t vehicle_tags_malformed_ = 0, vehicle_samples_refused_ = 0, vehicle_writers_refused_ = 0;
  // Publication schedule (monotonic).
  int64_t next_publish_ = 0, next_map_ = 0, next_status_ = 0, next_health_ = 0;
  // tessera/map_update: the world map's deltas for the gateway.
  MapDeltaTracker map_deltas_;  // what each chunk held at its last publication
  uint64_t session_id_ = 0;     // random per process: the gateway tells restarts apart
  uint64_t world_update_sequence_ = 0, world_update_bytes_ = 0, world_update_chunks_ = 0;
  uint64_t fused_published_ = 0;  // samples fused when publishGrid() last took the dirty chunks
  uint64_t foreign_seen_ = 0;     // the fuser's foreign count at the last afterFuse()
  StageLaps loop_laps_;           // the loop thread's wall time by stage, since start()
  FusionThreadsCpu threads_cpu_;  // read by finish(), less what start() read
  FusionThreadsCpu cpu_at_start_;
};

}  // namespace tessera
