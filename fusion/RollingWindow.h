#pragma once
// The window of the world grid that fusion publishes around the vehicle (rt/map,
// 60 m x 30 m at 5 cm by default, as in the GPU paper). The grid itself stays
// world-aligned and sparse (core/WorldGrid.h): the window only chooses which
// cells go out, so following the vehicle never resamples old data, and it moves
// by whole cells. It moves in steps of shift_step_cells (one 64-cell chunk by
// default) and only once the vehicle is more than a step away from the window's
// centre: between moves a ROS 2 map and its updates share one geometry
// (rt/map_updates are offsets into the last rt/map), and pose jitter at a step
// boundary does not make the window flicker.
#include <cstdint>

#include "core/Expected.h"
#include "core/WorldGrid.h"

namespace tessera {

struct RollingWindowOptions {
  double width_m = 60.0;       // along world x
  double height_m = 30.0;      // along world y
  int shift_step_cells = 64;   // one chunk: 3.2 m at 5 cm
  Status validate(double cell_m) const;
};

enum class WindowChange { kUnchanged, kMoved };

class RollingWindow {
 public:
  RollingWindow(RollingWindowOptions options, double cell_m);

  // Follows the vehicle at (x_m, y_m) in the world frame. The first call places the window.
  WindowChange follow(double x_m, double y_m);
  bool placed() const { return placed_; }
  // Half-open world cell bounds of the window (empty until placed).
  const CellBounds& bounds() const { return bounds_; }
  int64_t widthCells() const { return width_cells_; }
  int64_t heightCells() const { return height_cells_; }
  double cellSize() const { return cell_m_; }
  // World coordinates of the window's lower-left corner (the ROS map origin).
  double originX_m() const { return static_cast<double>(bounds_.min_x) * cell_m_; }
  double originY_m() const { return static_cast<double>(bounds_.min_y) * cell_m_; }

 private:
  RollingWindowOptions options_;
  double cell_m_;
  int64_t width_cells_, height_cells_;
  CellBounds bounds_;
  bool placed_ = false;
};

}  // namespace tessera
