#include "fusion/RollingWindow.h"

#include <cmath>
#include <cstdlib>

#include "core/Check.h"
#include "core/IntegerDivision.h"

namespace tessera {

Status RollingWindowOptions::validate(double cell_m) const {
  if (!(cell_m > 0.0)) return MakeError(ErrorKind::kInvalidArgument, "cell_m must be > 0");
  if (!(width_m >= cell_m && height_m >= cell_m && width_m / cell_m <= 65536 && height_m / cell_m <= 65536))
    return MakeError(ErrorKind::kInvalidArgument, "window width_m and height_m must be 1..65536 cells");
  if (shift_step_cells < 1 || shift_step_cells > 65536)
    return MakeError(ErrorKind::kInvalidArgument, "shift_step_cells must be in 1..65536");
  return OkStatus();
}

RollingWindow::RollingWindow(RollingWindowOptions options, double cell_m)
    : options_(options),
      cell_m_(cell_m),
      width_cells_(std::llround(options.width_m / cell_m)),
      height_cells_(std::llround(options.height_m / cell_m)) {
  TESSERA_CHECK(options_.validate(cell_m).ok());
}

WindowChange RollingWindow::follow(double x_m, double y_m) {
  if (!std::isfinite(x_m) || !std::isfinite(y_m)) return WindowChange::kUnchanged;
  const int64_t cx = static_cast<int64_t>(std::floor(x_m / cell_m_));
  const int64_t cy = static_cast<int64_t>(std::floor(y_m / cell_m_));
  const int64_t step = options_.shift_step_cells;
  if (placed_) {
    const int64_t dx = cx - (bounds_.min_x + width_cells_ / 2), dy = cy - (bounds_.min_y + height_cells_ / 2);
    if (std::llabs(dx) <= step && std::llabs(dy) <= step) return WindowChange::kUnchanged;
  }
  // Centred on the vehicle's cell, the lower-left corner snapped to whole steps.
  const int64_t min_x = step * FloorDiv(cx - width_cells_ / 2 + step / 2, step);
  const int64_t min_y = step * FloorDiv(cy - height_cells_ / 2 + step / 2, step);
  const CellBounds b{min_x, min_y, min_x + width_cells_, min_y + height_cells_};
  const bool moved = !placed_ || b.min_x != bounds_.min_x || b.min_y != bounds_.min_y;
  bounds_ = b;
  placed_ = true;
  return moved ? WindowChange::kMoved : WindowChange::kUnchanged;
}

}  // namespace tessera
