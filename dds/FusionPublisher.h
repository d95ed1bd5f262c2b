#pragma once
// The fusion service's FusionSink on DDS: the changed chunks on tessera/grid and
// their deltas on tessera/map_update (the gateway's world map), the rolling window
// for ROS 2 tools on rt/map and rt/map_updates, and the service's health on
// tessera/fusion_status and tessera/sensor_status. QoS: dds/DdsContext.h.
#include <map>
#include <memory>
#include <string>

#include "GridPubSubTypes.h"
#include "MapUpdatePubSubTypes.h"
#include "Ros2OccupancyGridPubSubTypes.h"
#include "StatusPubSubTypes.h"
#include "dds/DdsContext.h"
#include "fusion/FusionSink.h"

namespace tessera {

class FusionPublisher final : public FusionSink {
 public:
  // Creates the writers in `ctx`, which must outlive the publisher. `map_frame`:
  // the frame_id of rt/map.
  static Expected<std::unique_ptr<FusionPublisher>> Create(DdsContext& ctx, std::string map_frame);

  bool publishChunk(ChunkKey key, const WorldGrid::Chunk& chunk, double cell_m, uint64_t revision,
                    int64_t stamp_ns) override;
  void retireChunk(ChunkKey key) override;
  MapUpdateWrite publishMapUpdate(const MapUpdate& update) override;
  bool publishWindow(const std::vector<int8_t>& raster, const RollingWindow& window, int64_t stamp_ns,
                     int64_t map_load_ns) override;
  bool publishWindowUpdate(const std::vector<int8_t>& cells, const RasterRect& rect, int64_t stamp_ns) override;
  // rt/<vehicle>/map and rt/<vehicle>/map_updates, with rt/map's QoS and frame.
  bool openVehicleWindow(const std::string& vehicle) override;
  bool publishVehicleWindow(const std::string& vehicle, const std::vector<int8_t>& raster, const RollingWindow& window,
                            int64_t stamp_ns, int64_t map_load_ns) override;
  bool publishVehicleWindowUpdate(const std::string& vehicle, const std::vector<int8_t>& cells, const RasterRect& rect,
                                  int64_t stamp_ns) override;
  void publishSensorStatus(const std::string& fusion_id, int64_t stamp_ns, const SensorStatReport& stat) override;
  void publishFusionStatus(const FusionStatusReport& status) override;
  // On stderr, as "tessera fusion: <line>".
  void note(const std::string& line) override;

 private:
  FusionPublisher(DdsContext& ctx, std::string map_frame) : ctx_(ctx), map_frame_(std::move(map_frame)) {}
  bool writeWindow(dds::DataWriter* writer, const std::vector<int8_t>& raster, const RollingWindow& window,
                   int64_t stamp_ns, int64_t map_load_ns);
  bool writeWindowUpdate(dds::DataWriter* writer, const std::vector<int8_t>& cells, const RasterRect& rect,
                         int64_t stamp_ns);

  DdsContext& ctx_;
  std::string map_frame_;
  struct VehicleWriters {
    dds::DataWriter *map = nullptr, *map_updates = nullptr;
  };
  std::map<std::string, VehicleWriters> vehicle_writers_;  // made by openVehicleWindow
  dds::DataWriter *grid_writer_ = nullptr, *status_writer_ = nullptr, *sensor_status_writer_ = nullptr,
                  *map_writer_ = nullptr, *map_update_writer_ = nullptr, *world_update_writer_ = nullptr;
  // Kept from sample to sample for their memory.
  msg::GridChunk chunk_msg_;
  msg::MapUpdate world_update_msg_;
  msg::MapUpdatePubSubType world_update_type_;  // serialized sizes for the stats
  nav_msgs::msg::dds_::OccupancyGrid_ map_msg_;
  map_msgs::msg::dds_::OccupancyGridUpdate_ update_msg_;
};

}  // namespace tessera
