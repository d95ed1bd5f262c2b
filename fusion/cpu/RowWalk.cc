#include "fusion/cpu/RowWalk.h"

#include <algorithm>
#include <cmath>

namespace tessera::cpu {
namespace {

// LaneTables reads the direction tables as (x, y) pairs of doubles.
static_assert(sizeof(Vec) == 2 * sizeof(double));

void ScalarFill(const void* walk, int64_t r, int64_t begin, int64_t end, float* dst) {
  static_cast<const RowWalk*>(walk)->fillScalar(r, begin, end, dst);
}

SimdLevel LevelFor(SimdLevel level, const CellKernels& k, const BeamCopy& copy) {
  if (level == SimdLevel::kBest) level = ResolveSimdLevel(level);
  // The vector kernels take the narrow box only (the two-cell read of beamTerm), and
  // beams narrow enough for their short sine series (|x| <= 0.5 rad).
  if (!k.narrow || !copy.indexable32() || k.inc > 0.2)
    return SimdLevel::kSse2;
  return level;
}

}  // namespace

RowWalk::RowWalk(const CellKernels& kernels, const RowFrame& frame, const double* zero_r2, double near_radius_m,
                 const BeamTables& beams, const BeamCopy& copy, SimdLevel level)
    : k_(kernels),
      frame_(frame),
      zero_r2_(zero_r2),
      near_r2_(near_radius_m * near_radius_m),
      rho1_bound2_(kernels.s.rho1 * kernels.s.rho1 * (1.0 + 1e-9)),
      level_(LevelFor(level, kernels, copy)) {
  if (level_ == SimdLevel::kSse2) return;
  const CellKernels& k = kernels;
  LaneTables& t = lanes_;
  t.near_r2 = near_r2_;
  t.rho1 = k.s.rho1;
  t.h = k.s.h, t.r0 = k.s.r0, t.inv_dr = k.s.inv_dr, t.hu = k.s.hu, t.scale = k.scale;
  t.inc = k.inc, t.inv_inc = k.inv_inc, t.slot0 = k.slot0, t.first_centre = k.first_centre, t.half_width = k.half_width;
  t.count = k.count;
  t.wrap = k.wrap;
  t.slot = &beams.slot().data()->x;
  t.zero_r2 = zero_r2;
  t.lo_edge = &beams.lo_edge().data()->x;
  t.hi_edge = &beams.hi_edge().data()->x;
  t.beam_stride = static_cast<int32_t>(copy.beam_stride);
  for (int o = -1; o <= 1; ++o)
    for (int side = 0; side < 2; ++side) {
      const double delta = (o + 0.5) * k.inc + (side == 0 ? -k.half_width : k.half_width);
      t.edge_cos[2 * (o + 1) + side] = std::cos(delta);
      t.edge_sin[2 * (o + 1) + side] = std::sin(delta);
    }
  t.slot_cos = std::cos(k.inc), t.slot_sin = std::sin(k.inc);
  t.short_series = k.inc <= 0.02;
  t.padded = copy.padded_values.data();
  t.edge_sum = &beams.edge_sum().data()->x;
  t.reciprocal = beams.reciprocal().data();
  t.sat = copy.sat.data();
  t.stride = static_cast<int32_t>(copy.stride);
  t.near_cells = copy.near_cells;
  t.ex_x = frame.ex.x, t.ex_y = frame.ex.y, t.ey_x = frame.ey.x, t.ey_y = frame.ey.y;
  t.dx = k.s.dx, t.dr = k.s.dr;
  t.max_samples = k.max_samples;
  t.check_aperture = k.check_aperture;
}

void RowWalk::fill(int64_t r, int64_t begin, int64_t end, float* dst) const {
  if (level_ == SimdLevel::kSse2) {
    fillScalar(r, begin, end, dst);
    return;
  }
  const Eigen::Vector2d c0 = frame_.origin(r);
  LaneRow row;
  row.tables = &lanes_;
  row.scalar = &ScalarFill;
  row.walk = this;
  row.r = r;
  row.p0x = c0.x(), row.p0y = c0.y();
  row.begin = begin, row.end = end;
  row.dst = dst;
  if (level_ == SimdLevel::kAvx512) {
    FillRowAvx512(row);
  } else {
    FillRowAvx2(row);
  }
}

void RowWalk::fillScalar(int64_t r, int64_t begin, int64_t end, float* dst) const {
  const CellKernels& k = k_;
  const int count = k.count;
  const bool wrap = k.wrap;
  const double h = k.s.h, r0 = k.s.r0, inv_dr = k.s.inv_dr, rho1 = k.s.rho1, scale = k.scale;
  const Vec* const slot = k.slot;
  const Vec ex = frame_.ex;
  const Eigen::Vector2d c0 = frame_.origin(r);
  const double p0x = c0.x(), p0y = c0.y();
  // The row crosses the ray behind the sensor (angle +-pi) at most once; the
  // incremental walk resynchronises there.
  int64_t seam = -1;
  if (ex.y != 0.0) {
    const double t = -p0y / ex.y;
    if (p0x + t * ex.x < 0.0 && t > -1.0 && t < static_cast<double>(frame_.width))
      seam = static_cast<int64_t>(std::floor(t)) + 1;
  }
  bool resync = true;
  int s = -1;
  for (int64_t i = begin; i < end; ++i) {
    const double di = static_cast<double>(i);
    const double px = p0x + di * ex.x, py = p0y + di * ex.y;
    const double r2 = px * px + py * py;
    if (r2 < near_r2_) {
      dst[i - begin] = k.nearValue(px, py, std::sqrt(r2));
      resync = true;
      continue;
    }
    if (!wrap && r2 < rho1_bound2_) {
      const double rho = std::sqrt(r2);
      if (rho < rho1) {
        int ja, jb;
        k.nearInterval(px, py, rho, ja, jb);
        dst[i - begin] = static_cast<float>(k.nearSum(ja, jb, px, py, (rho - r0) * inv_dr) * scale);
        resync = true;  // the slot is not walked here
        continue;
      }
    }
    if (resync || i == seam) {
      s = k.slotOf(px, py);
      resync = false;
    }
    // Usually at most one slot per cell: one branch-free step, then loops that rarely run.
    s += (s < count && Cross(slot[s + 1], px, py) >= 0.0) ? 1 : 0;
    while (s < count && Cross(slot[s + 1], px, py) >= 0.0) ++s;
    while (s >= 0 && Cross(slot[s], px, py) < 0.0) --s;
    if (r2 >= zero_r2_[s + 1]) {
      dst[i - begin] = 0.0f;
      continue;
    }
    const double rho = std::sqrt(r2);
    const double u = (rho - r0) * inv_dr;
    const CellKernels::RadialBox rb = k.radialBox(u);
    double sum = 0.0;
    if (rho >= rho1) {
      // The cell's own beam, and a neighbour only when the cell is within dx/2 of the
      // slot boundary on that side (beyond rho1 no other beam can reach the cell).
      if (wrap) {
        const int c = k.wrapped(s);
        sum = k.beamTerm(c, px, py, rb) + k.beamTerm(k.wrapped(c - 1), px, py, rb) + k.beamTerm(k.wrapped(c + 1), px, py, rb);
      } else {
        if (s >= 0 && s < count) sum += k.beamTerm(s, px, py, rb);
        if (s >= 1 && Cross(slot[s], px, py) < h) sum += k.beamTerm(s - 1, px, py, rb);
        if (s + 1 < count && -Cross(slot[s + 1], px, py) < h) sum += k.beamTerm(s + 1, px, py, rb);
      }
    } else if (wrap && (s - k.nearK(rho) < 0 || s + k.nearK(rho) >= count)) {
      // Near the sensor, across the seam of a full turn: beam by beam.
      const int n = std::min(k.nearK(rho), (count - 1) / 2);
      for (int j = s - n; j <= s + n; ++j) sum += k.beamTerm(k.wrapped(j), px, py, rb);
    } else {  // near the sensor a cell spans many beams: two partial ones and a run between
      int ja, jb;
      k.nearSearch(s, rho, px, py, ja, jb);
      sum = k.nearSum(ja, jb, px, py, u);
    }
    dst[i - begin] = static_cast<float>(sum * scale);
  }
}

}  // namespace tessera::cpu
