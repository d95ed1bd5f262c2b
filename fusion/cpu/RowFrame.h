#pragma once
// The warp's window (a rectangle of grid cells) seen from the field-of-view frame: where
// a row's first cell centre lies, and the step of one cell along a row and across rows.
#include <cstdint>

#include "core/Pose2.h"
#include "core/WorldGrid.h"
#include "fusion/cpu/Vec.h"

namespace tessera::cpu {

struct RowFrame {
  Eigen::Matrix2d R;   // world -> field-of-view rotation
  Eigen::Vector2d tr;  // world -> field-of-view translation
  CellBounds region;   // the window walked
  double dx = 0.0;     // cell side (m)
  Vec ex{}, ey{};      // one cell east and one cell north, in the field-of-view frame
  int64_t width = 0;   // cells per row

  static RowFrame Of(const Pose2& T_fov_world, const CellBounds& region, double dx) {
    RowFrame f;
    f.R = T_fov_world.rotation();
    f.tr = T_fov_world.translation();
    f.region = region;
    f.dx = dx;
    f.ex = {f.R(0, 0) * dx, f.R(1, 0) * dx};
    f.ey = {f.R(0, 1) * dx, f.R(1, 1) * dx};
    f.width = region.max_x - region.min_x;
    return f;
  }
  int64_t rows() const { return region.max_y - region.min_y; }
  // Centre of row r's first cell in the field-of-view frame (a value, not an Eigen
  // expression of temporaries).
  Eigen::Vector2d origin(int64_t r) const {
    return R * Eigen::Vector2d((region.min_x + 0.5) * dx, (region.min_y + r + 0.5) * dx) + tr;
  }
};

}  // namespace tessera::cpu
