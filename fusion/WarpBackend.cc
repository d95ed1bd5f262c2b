#include "fusion/WarpBackend.h"

#include <algorithm>
#include <cmath>

#include "core/Check.h"

namespace tessera {

float* SparsePatch::appendRun(int64_t iy, int64_t x0, int64_t n) {
  TESSERA_CHECK(n > 0);
  TESSERA_CHECK(runs.empty() || runs.back().iy < iy || (runs.back().iy == iy && runs.back().x1 <= x0));
  const size_t offset = values.size();
  runs.push_back({iy, x0, x0 + n, offset});
  values.resize(offset + static_cast<size_t>(n));
  return values.data() + offset;
}

float SparsePatch::at(int64_t ix, int64_t iy) const {
  // The first run not before (iy, ix + 1) in (row, x0) order; the cell is in the one before it.
  auto it = std::upper_bound(runs.begin(), runs.end(), std::pair<int64_t, int64_t>{iy, ix},
                             [](const std::pair<int64_t, int64_t>& c, const CellRun& r) {
                               return c.first != r.iy ? c.first < r.iy : c.second < r.x0;
                             });
  if (it == runs.begin()) return 0.0f;
  --it;
  if (it->iy != iy || ix < it->x0 || ix >= it->x1) return 0.0f;
  return values[it->offset + static_cast<size_t>(ix - it->x0)];
}

CellBounds SparsePatch::bounds() const {
  if (runs.empty()) return {};
  CellBounds b{INT64_MAX, runs.front().iy, INT64_MIN, runs.back().iy + 1};
  for (const CellRun& r : runs) b.min_x = std::min(b.min_x, r.x0), b.max_x = std::max(b.max_x, r.x1);
  return b;
}

void SparsePatch::toDense(GridPatch& out) const {
  std::fill(out.values.begin(), out.values.end(), 0.0f);
  const int64_t w = out.width();
  for (const CellRun& r : runs) {
    if (r.iy < out.region.min_y || r.iy >= out.region.max_y) continue;
    const int64_t x0 = std::max(r.x0, out.region.min_x), x1 = std::min(r.x1, out.region.max_x);
    if (x0 >= x1) continue;
    std::copy(values.begin() + static_cast<ptrdiff_t>(r.offset + static_cast<size_t>(x0 - r.x0)),
              values.begin() + static_cast<ptrdiff_t>(r.offset + static_cast<size_t>(x1 - r.x0)),
              out.values.begin() + (r.iy - out.region.min_y) * w + (x0 - out.region.min_x));
  }
}

Status WarpBackend::warpSparse(const PolarModel& model, const Pose2& T_world_sensor, const CellBounds& clip,
                               double cell_m, SparsePatch& out) {
  out.clear(cell_m);
  if (!(cell_m > 0.0) || !std::isfinite(cell_m))
    return MakeError(ErrorKind::kInvalidArgument, "cell_m must be finite and > 0");
  if (!T_world_sensor.isFinite()) return MakeError(ErrorKind::kInvalidArgument, "T_world_sensor is not finite");
  if (auto s = model.beams().validate(); !s) return s;
  if (auto s = model.radial().validate(); !s) return s;
  const CellBounds region = Intersect(clip, ModelFootprint(model, T_world_sensor, cell_m));
  if (region.empty()) return OkStatus();
  dense_scratch_.reset(region, cell_m);
  if (auto s = warp(model, T_world_sensor, dense_scratch_); !s) return s;
  const int64_t w = dense_scratch_.width();
  for (int64_t iy = region.min_y; iy < region.max_y; ++iy) {
    const float* row = dense_scratch_.values.data() + (iy - region.min_y) * w;
    int64_t a = 0, b = w;
    while (a < b && row[a] == 0.0f) ++a;
    while (b > a && row[b - 1] == 0.0f) --b;
    if (a < b) std::copy(row + a, row + b, out.appendRun(iy, region.min_x + a, b - a));
  }
  return OkStatus();
}

}  // namespace tessera
