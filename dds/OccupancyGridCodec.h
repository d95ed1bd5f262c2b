#pragma once
// The rolling window as ROS 2 messages: nav_msgs/OccupancyGrid on rt/map and
// map_msgs/OccupancyGridUpdate on rt/map_updates (idl/Ros2OccupancyGrid.idl).
// The raster is fusion/OccupancyRaster.h's: row-major, row 0 at the origin,
// int8 0..100, -1 unknown. The map frame is the world frame ("map" by default),
// the origin's orientation the identity (the grid is world-aligned).
#include <cstdint>
#include <string>
#include <vector>

#include "Ros2OccupancyGrid.h"
#include "core/Expected.h"

namespace tessera {

struct OccupancyGridGeometry {
  double origin_x_m = 0.0;  // world coordinates of cell (0, 0)'s lower-left corner
  double origin_y_m = 0.0;
  double cell_m = 0.05;
  uint32_t width_cells = 0;
  uint32_t height_cells = 0;
};

void EncodeOccupancyGrid(const std::vector<int8_t>& raster, const OccupancyGridGeometry& geometry, int64_t stamp_ns,
                         int64_t map_load_ns, const std::string& frame_id, nav_msgs::msg::dds_::OccupancyGrid_& out);

// One rectangle (x, y, width, height in cells of the last rt/map) and its cells.
void EncodeOccupancyGridUpdate(const std::vector<int8_t>& cells, int64_t x, int64_t y, int64_t width, int64_t height,
                               int64_t stamp_ns, const std::string& frame_id, map_msgs::msg::dds_::OccupancyGridUpdate_& out);

// Checks a received map: sizes agree, resolution finite and > 0, values in -1..100.
Status ValidateOccupancyGrid(const nav_msgs::msg::dds_::OccupancyGrid_& in);

}  // namespace tessera
