#pragma once
// Fusion's health as the service reports it, in core terms: the fields of
// tessera/fusion_status and tessera/sensor_status (idl/Status.idl, which documents
// each). The DDS adapter copies them into the IDL types.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/Pose2.h"
#include "fusion/RejectReason.h"

namespace tessera {

// What a sensor process took from its source and what became of it
// (tessera/source_status, idl/SourceStatus.idl, which documents each counter).
struct SourceStatReport {
  uint64_t readings_received = 0;
  uint64_t readings_published = 0;
  uint64_t readings_rejected = 0;
  uint64_t no_transform = 0;
  uint64_t tilted = 0;
  uint64_t late = 0;
  uint64_t no_camera_info = 0;
  bool transform_seen = false;
  double newest_transform_age_s = 0.0;
};

// A sensor's newest source status as fusion received it.
struct SourceStatusReport {
  std::string source;       // "sim", "log", "ros2", "tum", "nyu"
  std::string pose_source;  // "tf", "odom", "fixed", "recorded"
  std::string state;        // "running", "finished", "stopped" (idl/SourceStatus.idl)
  int64_t stamp_ns = 0;     // the sensor process's wall clock
  int64_t received_ns = 0;  // fusion's wall clock when it arrived
  SourceStatReport stat;
};

struct SensorStatReport {
  std::string sensor_id;
  uint64_t samples_fused = 0;
  uint64_t last_sequence = 0;
  int64_t last_stamp_ns = 0;
  int64_t last_received_ns = 0;  // fusion's wall clock when the last sample arrived
  bool stale = false;
  bool alive = false;
  uint64_t samples_received = 0;
  uint64_t samples_dropped = 0;
  uint64_t samples_rejected = 0;  // the sum of rejected_by_reason
  // Indexed by RejectReason (fusion/RejectReason.h).
  std::array<uint64_t, kRejectReasons> rejected_by_reason{};
  uint64_t source_gaps = 0;
  float received_per_s = 0.0f;
  float fused_per_s = 0.0f;
  uint16_t queue_depth = 0;
  std::string overflow;  // fusion/SensorQueues.h ToString(OverflowPolicy)
  bool source_reported = false;  // a tessera/source_status arrived: `source` holds the newest
  SourceStatusReport source;
  // The last fused sample's poses and the span of its beams (idl/Status.idl).
  bool pose_known = false;
  Pose2 T_world_vehicle;
  Pose2 T_world_sensor;
  double fov_first_angle_rad = 0.0;
  double fov_span_rad = 0.0;
  double max_range_m = 0.0;
};

struct FusionStatusReport {
  std::string fusion_id;
  int64_t stamp_ns = 0;
  uint64_t samples_received = 0;
  uint64_t samples_fused = 0;
  uint64_t samples_rejected = 0;
  uint64_t chunks_published = 0;
  std::string last_error;
  std::vector<SensorStatReport> sensors;
  uint64_t samples_dropped = 0;
  float received_per_s = 0.0f;
  float fused_per_s = 0.0f;
  float latency_p50_ms = 0.0f;
  float latency_p99_ms = 0.0f;
  uint32_t sensors_stale = 0;
  uint64_t chunks_resident = 0;
  double window_origin_x_m = 0.0;
  double window_origin_y_m = 0.0;
  uint64_t session_id = 0;
  uint64_t map_update_sequence = 0;
  uint64_t samples_fused_published = 0;
  uint32_t queue_depth = 0;  // all sensors' queues
  // Sharded (GridFuserOptions::shard): this process's shard of shard_count (1:
  // unsharded) and the samples skipped as foreign (FusionStats::received_foreign).
  int32_t shard_index = 0;
  int32_t shard_count = 1;
  uint64_t samples_foreign = 0;
  // LatencyHistogram::kBucketBoundsMs, and per histogram its cumulative counts at
  // each bound and +Inf last (idl/Status.idl).
  std::vector<double> histogram_bounds_ms;
  std::vector<uint64_t> latency_buckets;
  double latency_sum_ms = 0.0;
  uint64_t latency_count = 0;
  std::vector<uint64_t> warp_buckets;
  double warp_sum_ms = 0.0;
  uint64_t warp_count = 0;
};

}  // namespace tessera
