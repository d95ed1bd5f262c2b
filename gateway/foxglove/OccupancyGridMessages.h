#pragma once
// The gateway's map as ROS 2 messages, CDR-encoded for the Foxglove channels /map
// and /map_updates (pure over a MapSource; the bytes come from Fast DDS's generated
// types of idl/Ros2OccupancyGrid.idl, so they are what rt/map carries in ROS 2).
//
// The grid is the /map.pgm + /map.yaml export (gateway/MapExport.h) read the way
// map_server reads that pair: the same raster (level, blocks, origin, resolution)
// and the same trinary classes, occupied -> 100, free -> 0, unknown and never
// observed -> -1. Rows are ROS's order: row 0 is the SOUTHmost (at info.origin),
// the pgm's last row. Each payload starts with the 4-byte encapsulation header
// 00 01 00 00 (CDR, little endian), as ROS 2 samples do.
#include <cstdint>
#include <string>
#include <vector>

#include "core/Expected.h"
#include "gateway/MapExport.h"
#include "gateway/MapSource.h"

namespace tessera::foxglove {

// builtin_interfaces/Time.
struct Ros2Time {
  int32_t sec = 0;
  uint32_t nanosec = 0;
};
Ros2Time Ros2TimeOfNs(uint64_t unix_ns);

// The OccupancyGrid value of one log-odds value (NaN: never observed): 100, 0 or -1,
// by the export's thresholds.
int8_t OccupancyOf(float log_odds);

// The raster the map is sent as: level 0 if it has at most `max_cells` cells, else
// the finest level that does (PlanMapExport at each level).
Expected<MapRaster> PlanOccupancyGrid(const MapSource& source, uint64_t max_cells);

// The values of `blocks` (level-`raster.level` block indices, inside raster.blocks),
// row-major, row 0 = blocks.min_y. The empty map's raster reads as one -1.
Expected<std::vector<int8_t>> ReadOccupancy(const MapSource& source, const MapRaster& raster,
                                            const CellBounds& blocks);

// nav_msgs/msg/OccupancyGrid of the whole raster, CDR with its encapsulation header.
// map_load_time = stamp; origin = the raster's lower-left corner, identity rotation.
Expected<std::string> OccupancyGridCdr(const MapSource& source, const MapRaster& raster, Ros2Time stamp,
                                       const std::string& frame_id);

// The rectangles (level blocks, inside raster.blocks, each non-empty) that cover
// the changed world cells `cells` at the raster's level. More than `max_rects`
// rectangles become their bounding box.
std::vector<CellBounds> UpdateRects(const MapRaster& raster, const std::vector<CellBounds>& cells, size_t max_rects);

// map_msgs/msg/OccupancyGridUpdate of `blocks` (one of UpdateRects), x and y in the
// raster's cells from its south-west corner.
Expected<std::string> OccupancyGridUpdateCdr(const MapSource& source, const MapRaster& raster,
                                             const CellBounds& blocks, Ros2Time stamp, const std::string& frame_id);

// Whether two rasters are the same grid (level and blocks): an update made against
// one applies to a map sent as the other.
bool SameGrid(const MapRaster& a, const MapRaster& b);

}  // namespace tessera::foxglove
