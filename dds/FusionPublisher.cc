#include "dds/FusionPublisher.h"

#include <algorithm>
#include <cstdio>
#include <optional>
#include <type_traits>

#include "dds/GridCodec.h"
#include "dds/MapUpdateCodec.h"
#include "dds/OccupancyGridCodec.h"

namespace tessera {

namespace {

msg::SensorStat ToMsg(const SensorStatReport& r) {
  msg::SensorStat s;
  s.sensor_id(r.sensor_id.substr(0, 64));
  s.samples_fused(r.samples_fused);
  s.last_sequence(r.last_sequence);
  s.last_stamp_ns(r.last_stamp_ns);
  s.last_received_ns(r.last_received_ns);
  s.stale(r.stale);
  s.alive(r.alive);
  s.samples_received(r.samples_received);
  s.samples_rejected(r.samples_rejected);
  const auto by = [&](RejectReason reason) { return r.rejected_by_reason[static_cast<size_t>(reason)]; };
  s.samples_rejected_undecodable(by(RejectReason::kUndecodable));
  s.samples_rejected_invalid(by(RejectReason::kInvalid));
  s.samples_rejected_out_of_order(by(RejectReason::kOutOfOrder));
  s.samples_rejected_other(by(RejectReason::kOther));
  s.source_gaps(r.source_gaps);
  s.received_per_s(r.received_per_s);
  s.fused_per_s(r.fused_per_s);
  s.samples_dropped(r.samples_dropped);
  s.queue_depth(r.queue_depth);
  s.overflow(r.overflow);
  s.source_reported(r.source_reported);
  s.pose_known(r.pose_known);
  auto pose = [](const Pose2& p) {
    msg::Pose2D m;
    m.x_m(p.x_m);
    m.y_m(p.y_m);
    m.yaw_rad(p.yaw_rad);
    return m;
  };
  s.T_world_vehicle(pose(r.T_world_vehicle));
  s.T_world_sensor(pose(r.T_world_sensor));
  s.fov_first_angle_rad(r.fov_first_angle_rad);
  s.fov_span_rad(r.fov_span_rad);
  s.max_range_m(r.max_range_m);
  if (r.source_reported) {
    const SourceStatReport& in = r.source.stat;
    msg::SourceStat& out = s.source();
    out.readings_received(in.readings_received);
    out.readings_published(in.readings_published);
    out.readings_rejected(in.readings_rejected);
    out.no_transform(in.no_transform);
    out.tilted(in.tilted);
    out.late(in.late);
    out.no_camera_info(in.no_camera_info);
    out.transform_seen(in.transform_seen);
    out.newest_transform_age_s(in.newest_transform_age_s);
    s.source_kind(r.source.source.substr(0, 16));
    s.pose_source(r.source.pose_source.substr(0, 16));
    s.source_state(r.source.state.substr(0, 16));
    s.source_received_ns(r.source.received_ns);
  }
  return s;
}

}  // namespace

Expected<std::unique_ptr<FusionPublisher>> FusionPublisher::Create(DdsContext& ctx, std::string map_frame) {
  std::unique_ptr<FusionPublisher> p(new FusionPublisher(ctx, std::move(map_frame)));
  std::optional<Error> error;
  auto writer = [&](TopicKind k, dds::TopicDataType* t) -> dds::DataWriter* {
    if (error) {
      delete t;
      return nullptr;
    }
    auto w = ctx.createWriter(k, dds::TypeSupport(t));
    if (!w) {
      error = w.error();
      return nullptr;
    }
    return *w;
  };
  p->grid_writer_ = writer(TopicKind::kGrid, new msg::GridChunkPubSubType());
  p->status_writer_ = writer(TopicKind::kFusionStatus, new msg::FusionStatusPubSubType());
  p->sensor_status_writer_ = writer(TopicKind::kSensorStatus, new msg::SensorStatusPubSubType());
  p->map_writer_ = writer(TopicKind::kRos2Map, new nav_msgs::msg::dds_::OccupancyGrid_PubSubType());
  p->map_update_writer_ =
      writer(TopicKind::kRos2MapUpdates, new map_msgs::msg::dds_::OccupancyGridUpdate_PubSubType());
  p->world_update_writer_ = writer(TopicKind::kMapUpdate, new msg::MapUpdatePubSubType());
  if (error) return *error;
  return p;
}

bool FusionPublisher::publishChunk(ChunkKey key, const WorldGrid::Chunk& chunk, double cell_m, uint64_t revision,
                                   int64_t stamp_ns) {
  EncodeGridChunk(key, chunk, cell_m, revision, stamp_ns, chunk_msg_);
  return grid_writer_->write(&chunk_msg_);
}

void FusionPublisher::retireChunk(ChunkKey key) {
  // Out of the writer's transient-local history too (the instance is the key).
  chunk_msg_.cx(key.cx);
  chunk_msg_.cy(key.cy);
  grid_writer_->unregister_instance(&chunk_msg_, dds::HANDLE_NIL);
}

MapUpdateWrite FusionPublisher::publishMapUpdate(const MapUpdate& update) {
  EncodeMapUpdate(update, world_update_msg_);
  MapUpdateWrite w;
  w.serialized_bytes = world_update_type_.getSerializedSizeProvider(&world_update_msg_)();
  // Reliable, keep last: write() does not block on a slow gateway.
  w.written = world_update_writer_->write(&world_update_msg_);
  return w;
}

bool FusionPublisher::publishWindow(const std::vector<int8_t>& raster, const RollingWindow& window, int64_t stamp_ns,
                                    int64_t map_load_ns) {
  return writeWindow(map_writer_, raster, window, stamp_ns, map_load_ns);
}

bool FusionPublisher::publishWindowUpdate(const std::vector<int8_t>& cells, const RasterRect& r, int64_t stamp_ns) {
  return writeWindowUpdate(map_update_writer_, cells, r, stamp_ns);
}

bool FusionPublisher::openVehicleWindow(const std::string& vehicle) {
  if (vehicle_writers_.count(vehicle)) return true;
  // The ROS 2 topics /<vehicle>/map and /<vehicle>/map_updates: the vehicle's
  // namespace, which a name token always makes valid (core/VehicleName.h).
  auto map = ctx_.createWriterOn(TopicKind::kRos2Map, "rt/" + vehicle + "/map",
                                 dds::TypeSupport(new nav_msgs::msg::dds_::OccupancyGrid_PubSubType()));
  if (!map) {
    note(map.error().ToString());
    return false;
  }
  auto updates = ctx_.createWriterOn(TopicKind::kRos2MapUpdates, "rt/" + vehicle + "/map_updates",
                                     dds::TypeSupport(new map_msgs::msg::dds_::OccupancyGridUpdate_PubSubType()));
  if (!updates) {
    note(updates.error().ToString());
    return false;
  }
  vehicle_writers_[vehicle] = {*map, *updates};
  return true;
}

bool FusionPublisher::publishVehicleWindow(const std::string& vehicle, const std::vector<int8_t>& raster,
                                           const RollingWindow& window, int64_t stamp_ns, int64_t map_load_ns) {
  auto it = vehicle_writers_.find(vehicle);
  return it != vehicle_writers_.end() && writeWindow(it->second.map, raster, window, stamp_ns, map_load_ns);
}

bool FusionPublisher::publishVehicleWindowUpdate(const std::string& vehicle, const std::vector<int8_t>& cells,
                                                 const RasterRect& r, int64_t stamp_ns) {
  auto it = vehicle_writers_.find(vehicle);
  return it != vehicle_writers_.end() && writeWindowUpdate(it->second.map_updates, cells, r, stamp_ns);
}

bool FusionPublisher::writeWindow(dds::DataWriter* writer, const std::vector<int8_t>& raster,
                                  const RollingWindow& window, int64_t stamp_ns, int64_t map_load_ns) {
  OccupancyGridGeometry g;
  g.origin_x_m = window.originX_m();
  g.origin_y_m = window.originY_m();
  g.cell_m = window.cellSize();
  g.width_cells = static_cast<uint32_t>(window.widthCells());
  g.height_cells = static_cast<uint32_t>(window.heightCells());
  EncodeOccupancyGrid(raster, g, stamp_ns, map_load_ns, map_frame_, map_msg_);
  return writer->write(&map_msg_);
}

bool FusionPublisher::writeWindowUpdate(dds::DataWriter* writer, const std::vector<int8_t>& cells, const RasterRect& r,
                                        int64_t stamp_ns) {
  EncodeOccupancyGridUpdate(cells, r.x, r.y, r.width, r.height, stamp_ns, map_frame_, update_msg_);
  return writer->write(&update_msg_);
}

void FusionPublisher::publishSensorStatus(const std::string& fusion_id, int64_t stamp_ns,
                                          const SensorStatReport& stat) {
  msg::SensorStatus m;
  m.fusion_id(fusion_id.substr(0, 64));
  m.sensor_id(stat.sensor_id.substr(0, 64));
  m.stamp_ns(stamp_ns);
  m.stat(ToMsg(stat));
  sensor_status_writer_->write(&m);
}

void FusionPublisher::publishFusionStatus(const FusionStatusReport& r) {
  msg::FusionStatus st;
  st.fusion_id(r.fusion_id.substr(0, 64));
  st.stamp_ns(r.stamp_ns);
  st.samples_received(r.samples_received);
  st.samples_fused(r.samples_fused);
  st.samples_rejected(r.samples_rejected);
  st.chunks_published(r.chunks_published);
  st.last_error(r.last_error.substr(0, 255));
  st.samples_dropped(r.samples_dropped);
  st.received_per_s(r.received_per_s);
  st.fused_per_s(r.fused_per_s);
  st.latency_p50_ms(r.latency_p50_ms);
  st.latency_p99_ms(r.latency_p99_ms);
  st.chunks_resident(r.chunks_resident);
  st.window_origin_x_m(r.window_origin_x_m);
  st.window_origin_y_m(r.window_origin_y_m);
  st.session_id(r.session_id);
  st.map_update_sequence(r.map_update_sequence);
  st.samples_fused_published(r.samples_fused_published);
  st.queue_depth(r.queue_depth);
  // The IDL bounds (16 bounds, 17 buckets) hold LatencyHistogram's; cut to them anyway
  // so a longer report cannot make the write fail.
  const auto bounded = [](const auto& v, size_t n) {
    return std::remove_cvref_t<decltype(v)>(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(std::min(v.size(), n)));
  };
  st.histogram_bounds_ms(bounded(r.histogram_bounds_ms, 16));
  st.latency_buckets(bounded(r.latency_buckets, 17));
  st.latency_sum_ms(r.latency_sum_ms);
  st.latency_count(r.latency_count);
  st.warp_buckets(bounded(r.warp_buckets, 17));
  st.warp_sum_ms(r.warp_sum_ms);
  st.warp_count(r.warp_count);
  st.shard_index(r.shard_index);
  st.shard_count(r.shard_count);
  st.samples_foreign(r.samples_foreign);
  for (const SensorStatReport& s : r.sensors) st.sensors().push_back(ToMsg(s));
  st.sensors_stale(r.sensors_stale);
  status_writer_->write(&st);
}

void FusionPublisher::note(const std::string& line) { std::fprintf(stderr, "tessera fusion: %s\n", line.c_str()); }

}  // namespace tessera
