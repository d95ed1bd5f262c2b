#pragma once
// What one cell's value is made of, per cell (centre p in the field-of-view frame, side
// dx), as inline functions: the row walk calls them for every candidate cell, so they
// must inline into it.
//   box:          beam b's model integrated over the cell's radial extent [u - hu, u + hu];
//   beamWeight:   its angular weight (times dx), the area fraction of a square cut by
//                 lines perpendicular to one of its axes;
//   nearSum:      near the sensor, where a cell spans many beams: the two partial ones
//                 and the whole ones between them through the summed-area table;
//   nearValue:    the supersampled cells next to the sensor (a lattice of point samples).
// Reads the scan's tables (BeamTables, BeamCopy) that the earlier stages filled. The two
// called once per cell of the walk (nearInterval, nearValue) are always inlined, as the
// compiler does for the rest where it pays.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "core/FastAtan2.h"
#include "fusion/cpu/BeamCopy.h"
#include "fusion/cpu/BeamTables.h"
#include "fusion/cpu/CellScale.h"
#include "fusion/cpu/Vec.h"

namespace tessera::cpu {

// floor() of a value well inside the int64 range, without the libm call that the x86-64
// baseline makes of std::floor (SSE2 has no rounding instruction): truncate, then step
// down where truncation rounded up. Per near cell it is a large share of the work.
inline double FloorSmall(double x) {
  const double t = static_cast<double>(static_cast<int64_t>(x));
  return t > x ? t - 1.0 : t;
}

class CellKernels {
 public:
  using Beam = BeamCopy::Beam;

  // Where the radial box of a cell falls: worked out once per cell for the one to three
  // beams it weighs, not per beam. It covers cells k and k + 1 (k >= -1).
  struct RadialBox {
    double u;       // the cell centre's radial position, in radial cells
    int k;          // floor of the box's near end
    double wa, wb;  // how much of the box falls in cell k and in cell k + 1
  };

  CellKernels(const BeamTables& beams, const BeamCopy& copy, const CellScale& cell_scale, Vec ex, Vec ey,
              int max_samples_per_axis)
      : s(cell_scale),
        count(beams.count),
        inc(beams.inc),
        inv_inc(1.0 / beams.inc),
        half_width(beams.half_width),
        first_centre(beams.first_centre),
        slot0(beams.first_centre - 0.5 * beams.inc),
        wrap(beams.wraps()),
        check_aperture(beams.half_width < 0.5 * beams.inc - 1e-12),
        narrow(!cell_scale.wideBox()),
        scale(1.0 / (cell_scale.dx * 2.0 * cell_scale.hu)),  // 1/dx for the angular weight, 1/(2 hu) for the box
        near_cells(copy.near_cells),
        stride(copy.stride),
        max_samples(max_samples_per_axis),
        ex(ex),
        ey(ey),
        beam(copy.beam.data()),
        slot(beams.slot().data()),
        edge_sum(beams.edge_sum().data()),
        reciprocal(beams.reciprocal().data()),
        sat(copy.sat.data()) {}

  // Integral of beam b's model over radial cells [u - hu, u + hu]: the cumulative sum is
  // piecewise linear, so this is exact for a piecewise-constant model. Branch-free (the
  // clamps are min/max): which side of a cell boundary a cell falls is not predictable.
  double box(const Beam& b, double u) const {
    const double n = b.cells;
    auto cum = [&](double x) -> double {
      x = std::min(std::max(x, 0.0), n);
      const int k = std::min(static_cast<int>(x), b.cells - 1);
      return b.prefix[k] + (x - k) * (b.prefix[k + 1] - b.prefix[k]);
    };
    return cum(u + s.hu) - cum(u - s.hu);
  }
  // Angular weight (times dx) of beam b for the cell at p.
  double beamWeight(const Beam& b, double px, double py) const {
    return std::min(s.h, Cross(b.lo, px, py)) + std::min(s.h, -Cross(b.hi, px, py));
  }
  RadialBox radialBox(double u) const {
    const double lo = std::max(u - s.hu, -1.0);
    const int k = static_cast<int>(lo + 1.0) - 1;  // floor(lo)
    const double split = k + 1.0, hi = u + s.hu;
    return {u, k, std::min(split, hi) - lo, std::max(0.0, hi - split)};
  }
  // Beam j's weight times its radial box. When the box is at most one radial cell wide
  // (grid cells no larger than radial cells, the usual case) that is two cells, read
  // straight from the values; a beam whose cells end before the box (k >= its cells)
  // reads its two trailing zeros.
  [[gnu::always_inline]] double beamTerm(int j, double px, double py, const RadialBox& rb) const {
    const Beam& b = beam[j];
    const double weight = std::max(0.0, beamWeight(b, px, py));
    if (!narrow) return weight * box(b, rb.u);
    const int k = std::min(rb.k, b.cells);
    return weight * (rb.wa * b.padded[k + 1] + rb.wb * b.padded[k + 2]);
  }
  // Sum over beams [j0, j1) of their cumulative sums at radial position x (x < near_cells).
  double runCum(int j0, int j1, double x) const {
    if (x <= 0.0) return 0.0;
    x = std::min(x, near_cells - 1.0);
    const int k = static_cast<int>(x);
    const double* a = sat + static_cast<size_t>(j0) * stride + k;
    const double* b = sat + static_cast<size_t>(j1) * stride + k;
    const double lo = b[0] - a[0];
    return lo + (x - k) * ((b[1] - a[1]) - lo);
  }
  // A beam index of a full turn, taken round the seam.
  int wrapped(int j) const { return j < 0 ? j + count : (j >= count ? j - count : j); }
  // Beams either side of its slot that a cell at rho < rho1 can reach (one more for rounding).
  int nearK(double rho) const { return static_cast<int>(std::min<double>(count, s.h / (rho * s.sin_inc) + 2.0)); }
  // The slot (-1..count) of a point, from its angle.
  int slotOf(double px, double py) const {
    const double f = FloorSmall((FastAtan2(py, px) - slot0) / inc);
    return static_cast<int>(std::clamp(f, -1.0, static_cast<double>(count)));
  }
  // The beams of positive weight for a near cell, searched around its slot s: [ja, jb]
  // (ja > jb: none).
  void nearSearch(int slot_index, double rho, double px, double py, int& ja, int& jb) const {
    const int k = nearK(rho);
    ja = std::max(0, slot_index - k), jb = std::min(count - 1, slot_index + k);
    while (ja <= jb && beamWeight(beam[ja], px, py) <= 0.0) ++ja;
    while (jb > ja && beamWeight(beam[jb], px, py) <= 0.0) --jb;
  }
  // A near cell's sum over the beams [ja, jb] of positive weight: the two partial ones
  // and the whole ones between them.
  double nearSum(int ja, int jb, double px, double py, double u) const {
    double sum = 0.0;
    const RadialBox rb = radialBox(u);
    if (ja <= jb) sum += beamTerm(ja, px, py, rb);
    if (jb > ja) sum += beamTerm(jb, px, py, rb);
    if (jb > ja + 1) {
      // Whole beams: their weights sum to cross(D[jb] - D[ja+1], p); their mean box
      // comes from the summed-area table.
      const Vec d{edge_sum[jb].x - edge_sum[ja + 1].x, edge_sum[jb].y - edge_sum[ja + 1].y};
      const double w_run = Cross(d, px, py);
      const double boxes = runCum(ja + 1, jb, u + s.hu) - runCum(ja + 1, jb, u - s.hu);
      sum += w_run * boxes * reciprocal[jb - ja - 1];
    }
    return sum;
  }
  // A near cell's beams of positive weight, from its angle: beam j's weight is positive
  // iff the cell's centre lies less than dx/2 outside both its edge rays (if it is
  // dx/2 or more outside one, that term alone is <= -dx/2 and the other <= dx/2; if
  // less, both terms or their sum are > 0 within a quarter turn). With theta the
  // centre's angle and alpha = asin((dx/2) / rho), that is
  //   c_j - w < theta + alpha  and  c_j + w > theta - alpha   (c_j: beam centre, w: half width),
  // an open interval of j computed in O(1), rather than walking the interval's ends
  // cell by cell (a one-cell step moves them by dx / (rho inc) beams). Where a bound
  // falls within kEdgeSlack of a whole beam (angles rounded: atan2 to 3e-9 rad), the
  // weight itself decides, as the walk would; so the interval is exactly the beams of
  // positive weight.
  [[gnu::always_inline]] void nearInterval(double px, double py, double rho, int& ja, int& jb) const {
    constexpr double kEdgeSlack = 1e-4;  // in beams: 1e-4 x 0.5 deg = 9e-7 rad, 300 x the angle error
    const double x = std::min(1.0, s.h / rho);
    // asin by its series to x^11 for x <= 1/4 (truncation < 3e-9 rad): rho >= 2 cells.
    const double x2 = x * x;
    const double alpha =
        x <= 0.25 ? x * (1.0 + x2 * (1.0 / 6 + x2 * (3.0 / 40 + x2 * (15.0 / 336 + x2 * (105.0 / 3456 + x2 * (945.0 / 42240))))))
                  : std::asin(x);
    const double theta = FastAtan2(py, px) - first_centre;
    const double lo = (theta - alpha - half_width) * inv_inc;  // j > lo
    const double hi = (theta + alpha + half_width) * inv_inc;  // j < hi
    const double lo_whole = FloorSmall(lo + 0.5), hi_whole = FloorSmall(hi + 0.5);
    ja = static_cast<int>(std::clamp(FloorSmall(lo) + 1.0, 0.0, static_cast<double>(count)));
    jb = static_cast<int>(std::clamp(-FloorSmall(-hi) - 1.0, -1.0, count - 1.0));  // ceil(hi) - 1
    if (std::abs(lo - lo_whole) < kEdgeSlack && lo_whole >= 0.0 && lo_whole < count) {
      const int n = static_cast<int>(lo_whole);
      ja = positive(n, px, py) ? n : n + 1;
    }
    if (std::abs(hi - hi_whole) < kEdgeSlack && hi_whole >= 0.0 && hi_whole < count) {
      const int n = static_cast<int>(hi_whole);
      jb = positive(n, px, py) ? n : n - 1;
    }
  }
  // Value of the model at a point (point sampling, for the supersampled near cells).
  double pointValue(double x, double y) const {
    const double rho = std::sqrt(x * x + y * y);
    if (rho <= s.r0) return 0.0;
    const double theta = FastAtan2(y, x);
    const double f = (theta - slot0) / inc;
    if (!(f >= 0.0) || f > count) return 0.0;
    const int j = static_cast<int>(f);
    if (j == count && !wrap) return 0.0;
    if (j == count) return pointValueOf(0, theta - 2.0 * M_PI, rho);
    return pointValueOf(j, theta, rho);
  }
  // A near cell: an m x m lattice, m large enough for eq. 21 (m^2 ~ Cartesian / polar
  // cell area) and for a lattice step below one beam footprint and one radial cell at
  // the cell's nearest point.
  [[gnu::always_inline]] float nearValue(double px, double py, double rho) const {
    const double dx = s.dx, h = s.h, dr = s.dr;
    const double rho_min = std::max(rho - h * M_SQRT2, 0.5 * h);
    const double want =
        std::max({std::sqrt(dx * dx / (std::max(rho, h) * dr * inc)), dx / (rho_min * 2.0 * half_width), dx / dr});
    const int m = static_cast<int>(std::clamp(std::ceil(want), 1.0, static_cast<double>(max_samples)));
    double sum = 0.0;
    for (int a = 0; a < m; ++a) {
      const double fy = (a + 0.5) / m - 0.5;
      for (int b = 0; b < m; ++b) {
        const double fx = (b + 0.5) / m - 0.5;
        sum += pointValue(px + fx * ex.x + fy * ey.x, py + fx * ex.y + fy * ey.y);
      }
    }
    return static_cast<float>(sum / (m * m));
  }

  const CellScale s;
  const int count;
  const double inc, inv_inc, half_width, first_centre, slot0;
  const bool wrap, check_aperture, narrow;
  const double scale;  // turns a weighted box sum into the cell's value
  const int near_cells;
  const size_t stride;
  const int max_samples;
  const Vec ex, ey;
  const Beam* const beam;
  const Vec* const slot;
  const Vec* const edge_sum;
  const double* const reciprocal;
  const double* const sat;

 private:
  bool positive(int j, double px, double py) const { return beamWeight(beam[j], px, py) > 0.0; }
  double pointValueOf(int j, double theta, double rho) const {
    if (check_aperture && std::abs(theta - (first_centre + j * inc)) > half_width + 1e-12) return 0.0;
    const double v = (rho - s.r0) * s.inv_dr;
    int i = static_cast<int>(v);
    if (static_cast<double>(i) == v) --i;            // cell i covers ]i, i+1]
    if (i < 0 || i >= beam[j].cells) return 0.0;  // the copied cells (an empty beam: one 0)
    return beam[j].padded[i + 1];
  }
};

}  // namespace tessera::cpu
