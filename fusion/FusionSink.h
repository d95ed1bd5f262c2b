#pragma once
// Where the fusion service's output goes: the grid's changed chunks, their deltas,
// the rolling window and the service's health. The DDS adapter
// (dds/FusionPublisher.h) writes them on their topics; a test records them.
// Called on the fusing thread only.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/MapUpdate.h"
#include "core/WorldGrid.h"
#include "fusion/FusionStatusReport.h"
#include "fusion/OccupancyRaster.h"
#include "fusion/RollingWindow.h"

namespace tessera {

struct MapUpdateWrite {
  size_t serialized_bytes = 0;  // of the sample as sent (the stats count them, written or not)
  bool written = false;
};

class FusionSink {
 public:
  virtual ~FusionSink() = default;
  // tessera/grid: one changed chunk with its new revision. Returns whether it was written.
  virtual bool publishChunk(ChunkKey key, const WorldGrid::Chunk& chunk, double cell_m, uint64_t revision,
                            int64_t stamp_ns) = 0;
  // An evicted chunk: it leaves the published history too (the gateway keeps it).
  virtual void retireChunk(ChunkKey key) = 0;
  // tessera/map_update: one sample of chunk deltas.
  virtual MapUpdateWrite publishMapUpdate(const MapUpdate& update) = 0;
  // rt/map: the whole rolling window (raster as fusion/OccupancyRaster.h makes it).
  virtual bool publishWindow(const std::vector<int8_t>& raster, const RollingWindow& window, int64_t stamp_ns,
                             int64_t map_load_ns) = 0;
  // rt/map_updates: one rectangle of the last published window.
  virtual bool publishWindowUpdate(const std::vector<int8_t>& cells, const RasterRect& rect, int64_t stamp_ns) = 0;
  // rt/<vehicle>/map and rt/<vehicle>/map_updates: one vehicle's window (a valid name,
  // core/VehicleName.h), as the two above. openVehicleWindow comes first, once per
  // vehicle, and makes its writers; false: they could not be made, and nothing of
  // that vehicle is published. A sink without ROS 2 outputs (a benchmark's, a test's)
  // keeps these: it opens no vehicle window.
  virtual bool openVehicleWindow(const std::string& /*vehicle*/) { return false; }
  virtual bool publishVehicleWindow(const std::string& /*vehicle*/, const std::vector<int8_t>& /*raster*/,
                                    const RollingWindow& /*window*/, int64_t /*stamp_ns*/, int64_t /*map_load_ns*/) {
    return false;
  }
  virtual bool publishVehicleWindowUpdate(const std::string& /*vehicle*/, const std::vector<int8_t>& /*cells*/,
                                          const RasterRect& /*rect*/, int64_t /*stamp_ns*/) {
    return false;
  }
  // tessera/sensor_status and tessera/fusion_status.
  virtual void publishSensorStatus(const std::string& fusion_id, int64_t stamp_ns, const SensorStatReport& stat) = 0;
  virtual void publishFusionStatus(const FusionStatusReport& status) = 0;
  // A line for the operator (a sensor switched policy or went stale, a rejected sample),
  // with what sensors sent (their ids) already escaped (core/LogEscape.h): print it as is.
  virtual void note(const std::string& line) = 0;
};

}  // namespace tessera
