#pragma once
// The row walk of CpuWarp (RowWalk.cc, CellKernels.h) for O::kWidth cells at once, as
// one template over the vector operations of an instruction set (O: LaneWalkAvx2.cc,
// LaneWalkAvx512.cc). Included only by those translation units, inside their own
// anonymous namespace; nothing here calls a function shared with other translation
// units (LaneTables.h says why).
//
// Each cell of a group takes its class's kernel, the group's lanes at once:
//   far:   rho >= rho1 (at most the cell's own beam and the two beside it);
//   near:  rho < rho1 outside the supersampled disc (the two partial beams and the
//          summed-area table between them);
//   super: the supersampled cells next to the sensor, one at a time, their lattice of
//          points a row at a time.
// A group hands back to the scalar walk only for near cells of a full-turn scanner
// (its seam), or a far cell whose slot the one-step check does not settle.
//
// The near and super paths compute the scalar walk's values with its operations in its
// order (the translation units are built with -ffp-contract=off): bit for bit. The far path
// is where the scalar walk spends its time, and there it differs in one way: a beam
// edge's signed distance from the cell, Cross(edge, p) = rho sin(theta - edge angle),
// comes from the cell's angle (FastAtan2, within 3e-9 rad) and sine and cosine series instead
// of from the edge directions gathered per lane, so that a cell reads from memory only
// each beam's two model cells. The slot itself is the arctangent's
// (exact away from the boundaries, hence the margin above). A weight then differs from
// the scalar one by at most rho * 3e-9 m (plus the series' 3e-16 rad) against dx / 2:
// the bound CpuWarpSimdTest checks per cell.
//
// Indices are worked in doubles (exact below 2^53) and converted only to address
// gathers; every gathered index is clamped into its table, whatever the lane holds.
//
// Expects the operations: D (doubles), M (lane mask), I (int32 indices), kWidth;
// set, iota, add, sub, mul, div, min, max, sqrt, floor, abs, neg; lt, le, gt, ge,
// mand, mor, mandnot (a and not b), none, firstN; sel(m, a, b) = m ? a : b; index(D),
// gather(const double*, I); pair(const float*, I, M, v0, v1) (two adjacent floats of
// the active lanes, widened to double);
// store(float*, D, n) (the first n lanes).

namespace lane_walk {

template <class O>
struct Walk {
  using D = typename O::D;
  using M = typename O::M;
  static constexpr int W = O::kWidth;

  const tessera::cpu::LaneTables& t;

  D c(double v) const { return O::set(v); }
  D clamp(D v, double lo, double hi) const { return O::max(O::min(v, c(hi)), c(lo)); }
  // Cross(a, px, py) = a.x * py - a.y * px for the (x, y) pairs of `table` at j.
  D cross(const double* table, D j, D px, D py) const {
    const D j2 = O::add(j, j);
    const D ax = O::gather(table, O::index(j2)), ay = O::gather(table, O::index(O::add(j2, c(1.0))));
    return O::sub(O::mul(ax, py), O::mul(ay, px));
  }
  // FastAtan2 (core/FastAtan2.h), the same operations per lane. A lane at (0, 0) gives
  // NaN here (the scalar one defers to std::atan2): such a cell is a supersampled one,
  // which never takes a vector path.
  D atan2(D y, D x) const {
    constexpr double kPi = 3.14159265358979323846;
    constexpr double kTan15 = 0.26794919243112270;
    constexpr double kInvSqrt3 = 0.57735026918962576;
    const D ax = O::abs(x), ay = O::abs(y);
    const M swap = O::gt(ay, ax);
    const D mx = O::sel(swap, ay, ax);
    D a = O::div(O::sel(swap, ax, ay), mx);
    const M big = O::gt(a, c(kTan15));
    a = O::sel(big, O::div(O::sub(a, c(kInvSqrt3)), O::add(c(1.0), O::mul(a, c(kInvSqrt3)))), a);
    const D offset = O::sel(big, c(kPi / 6), c(0.0));
    const D a2 = O::mul(a, a);
    D p = O::add(c(1.0 / 9), O::mul(a2, c(-1.0 / 11)));
    p = O::add(c(-1.0 / 7), O::mul(a2, p));
    p = O::add(c(1.0 / 5), O::mul(a2, p));
    p = O::add(c(-1.0 / 3), O::mul(a2, p));
    p = O::add(c(1.0), O::mul(a2, p));
    D r = O::mul(a, p);
    r = O::add(r, offset);
    r = O::sel(swap, O::sub(c(kPi / 2), r), r);
    r = O::sel(O::lt(x, c(0.0)), O::sub(c(kPi), r), r);
    return O::sel(O::lt(y, c(0.0)), O::neg(r), r);
  }

  struct Box {
    D k, wa, wb;  // CellKernels::RadialBox
  };
  Box radialBox(D u) const {
    const D lo = O::max(O::sub(u, c(t.hu)), c(-1.0));
    const D k = O::sub(O::floor(O::add(lo, c(1.0))), c(1.0));
    const D split = O::add(k, c(1.0)), hi = O::add(u, c(t.hu));
    return {k, O::sub(O::min(split, hi), lo), O::max(c(0.0), O::sub(hi, split))};
  }
  // CellKernels::beamWeight, then max(0, .): the weight of beam j (clamped into range).
  D weight(D j, D px, D py) const {
    const D w = O::add(O::min(c(t.h), cross(t.lo_edge, j, px, py)), O::min(c(t.h), O::neg(cross(t.hi_edge, j, px, py))));
    return O::max(w, c(0.0));
  }
  // Beam j's radial box (clamped into range): the two model cells of the narrow box,
  // at j * beam_stride + min(k, beam_stride - 3) + 1 (zeros past the beam's cells, as
  // the scalar walk's min(k, cells) reads). Only the `active` lanes are read (the
  // others are 0).
  D value(D j_raw, const Box& b, M active) const {
    const D j = clamp(j_raw, 0.0, t.count - 1.0);
    const D at = O::add(O::add(O::mul(j, c(static_cast<double>(t.beam_stride))), O::min(b.k, c(t.beam_stride - 3.0))),
                        c(1.0));
    D v0, v1;
    O::pair(t.padded, O::index(at), active, v0, v1);
    return O::add(O::mul(b.wa, v0), O::mul(b.wb, v1));
  }
  D value(D j_raw, const Box& b) const { return value(j_raw, b, O::firstN(W)); }
  // CellKernels::beamTerm for the narrow box (grid cells no wider than radial cells).
  D term(D j, D px, D py, const Box& b) const { return O::mul(weight(clamp(j, 0.0, t.count - 1.0), px, py), value(j, b)); }
  // CellKernels::runCum: sum over beams [j0, j1) of their cumulative sums at x.
  D runCum(D j0, D j1, D x) const {
    const M positive = O::gt(x, c(0.0));
    const D xc = O::min(O::max(x, c(0.0)), c(t.near_cells - 1.0));
    const D k = O::floor(xc);  // x >= 0: the truncation of the scalar code
    const D stride = c(static_cast<double>(t.stride));
    const D a = O::add(O::mul(j0, stride), k), b = O::add(O::mul(j1, stride), k);
    const D a0 = O::gather(t.sat, O::index(a)), a1 = O::gather(t.sat, O::index(O::add(a, c(1.0))));
    const D b0 = O::gather(t.sat, O::index(b)), b1 = O::gather(t.sat, O::index(O::add(b, c(1.0))));
    const D lo = O::sub(b0, a0);
    const D r = O::add(lo, O::mul(O::sub(xc, k), O::sub(O::sub(b1, a1), lo)));
    return O::sel(positive, r, c(0.0));
  }

  // sin(x) for 0 <= x <= inc <= 0.2 by its series: to x^11 (truncation below 1e-17),
  // or to x^5 where slots are at most 0.02 rad (every common scanner; below 3e-16).
  D sine(D x) const {
    const D x2 = O::mul(x, x);
    if (t.short_series) return O::mul(x, O::add(c(1.0), O::mul(x2, O::add(c(-1.0 / 6), O::mul(x2, c(1.0 / 120))))));
    D p = O::add(c(1.0 / 362880), O::mul(x2, c(-1.0 / 39916800)));
    p = O::add(c(-1.0 / 5040), O::mul(x2, p));
    p = O::add(c(1.0 / 120), O::mul(x2, p));
    p = O::add(c(-1.0 / 6), O::mul(x2, p));
    p = O::add(c(1.0), O::mul(x2, p));
    return O::mul(x, p);
  }
  // A beam's angular weight (times dx) from the edges' signed distances lo = Cross(lo
  // edge, p) and hi = -Cross(hi edge, p): CellKernels::beamWeight, then max(0, .).
  D edgeWeight(D lo, D hi) const { return O::max(O::add(O::min(c(t.h), lo), O::min(c(t.h), hi)), c(0.0)); }

  // cos(x) likewise: to x^10 (below 1e-17), or to x^6 for slots of at most 0.02 rad
  // (below 1e-17).
  D cosine(D x) const {
    const D x2 = O::mul(x, x);
    D p = t.short_series ? c(-1.0 / 720) : O::add(c(-1.0 / 720), O::mul(x2, O::add(c(1.0 / 40320), O::mul(x2, c(-1.0 / 3628800)))));
    p = O::add(c(1.0 / 24), O::mul(x2, p));
    p = O::add(c(-0.5), O::mul(x2, p));
    return O::add(c(1.0), O::mul(x2, p));
  }

  // A Cross(slot[b], p) for the (x, y) slot directions at b (clamped into the table).
  D slotCross(D b, D px, D py) const { return cross(t.slot, clamp(b, 0.0, t.count), px, py); }

  // Far cells (rho >= rho1) into `out`. False when one of `lanes` is a slot from where
  // the arctangent put it (the scalar walk then takes the group; it does not happen
  // with an arctangent good to 3e-9 rad).
  bool far(D px, D py, D rho, M lanes, D& out) const {
    const D count = c(static_cast<double>(t.count));
    // The slot from the angle: f in slots from slot boundary 0.
    const D f = O::mul(O::sub(atan2(py, px), c(t.slot0)), c(t.inv_inc));
    const D fl = O::floor(f);
    // Outside the field of view by more than a slot no beam reaches a cell beyond rho1.
    const M inside = t.wrap ? O::ge(f, c(-1e300)) : O::mand(O::ge(fl, c(-1.0)), O::le(fl, count));
    D s = clamp(fl, -1.0, t.count);
    // Within a margin of a slot boundary the arctangent's rounding could put a cell in
    // the slot beside its own: there the slot comes from the boundaries' directions, the
    // scalar walk's test (RowWalk.cc), one step either way.
    constexpr double kMargin = 1e-4;  // slots; the arctangent's error is below 1e-6 slot for 0.2 rad slots
    const D frac0 = O::sub(f, fl);
    const M edge = O::mand(O::mand(lanes, inside), O::mor(O::lt(frac0, c(kMargin)), O::gt(frac0, c(1.0 - kMargin))));
    if (!O::none(edge)) {
      const M forward = O::mand(O::lt(s, count), O::ge(slotCross(O::add(s, c(1.0)), px, py), c(0.0)));
      s = O::sel(O::mand(edge, forward), O::add(s, c(1.0)), s);
      const M backward = O::mand(O::ge(s, c(0.0)), O::lt(slotCross(s, px, py), c(0.0)));
      s = O::sel(O::mand(edge, backward), O::sub(s, c(1.0)), s);
      const M again = O::mor(O::mand(O::lt(s, count), O::ge(slotCross(O::add(s, c(1.0)), px, py), c(0.0))),
                             O::mand(O::ge(s, c(0.0)), O::lt(slotCross(s, px, py), c(0.0))));
      if (!O::none(O::mand(edge, again))) return false;
    }
    // The angle from boundary s in slots: in [0, 1) away from the margins, within 1e-4
    // of them at them.
    const D frac = O::sub(f, s);
    // No zero-radius test: past a beam's reach its box reads the trailing zeros of its
    // copy, so the terms are 0 there without it.
    const M live = inside;
    const Box b = radialBox(O::mul(O::sub(rho, c(t.r0)), c(t.inv_dr)));
    // p against slot boundary s, at angle a = frac * inc from it: S = rho sin a (its
    // signed distance), C = rho cos a. Any edge at delta past that boundary is then a
    // rotation: rho sin(a - delta) = S cos delta - C sin delta.
    const D a = O::mul(frac, c(t.inc));
    const D S = O::mul(rho, sine(a)), C = O::mul(rho, cosine(a));
    auto distance = [&](int e) { return O::sub(O::mul(S, c(t.edge_cos[e])), O::mul(C, c(t.edge_sin[e]))); };
    // Beam s + o's weight (o = -1, 0, 1): its edges are LaneTables' rotations 2(o+1), 2(o+1)+1.
    auto beamWeight = [&](int o) { return edgeWeight(distance(2 * (o + 1)), O::neg(distance(2 * (o + 1) + 1))); };
    D sum;
    if (t.wrap) {
      const D cs = O::sel(O::lt(s, c(0.0)), O::add(s, count), O::sel(O::ge(s, count), O::sub(s, count), s));
      const D cm = O::sub(cs, c(1.0)), cp = O::add(cs, c(1.0));
      const D wm = O::sel(O::lt(cm, c(0.0)), O::add(cm, count), cm);
      const D wp = O::sel(O::ge(cp, count), O::sub(cp, count), cp);
      sum = O::add(O::add(O::mul(beamWeight(0), value(cs, b)), O::mul(beamWeight(-1), value(wm, b))),
                   O::mul(beamWeight(1), value(wp, b)));
    } else {
      const M own = O::mand(O::ge(s, c(0.0)), O::lt(s, count));
      sum = O::sel(own, O::mul(beamWeight(0), value(s, b, own)), c(0.0));
      // Neighbours only within dx/2 of the slot boundary on their side, as the scalar
      // walk: boundary s is S itself, boundary s + 1 a rotation by one slot.
      const M lower = O::mand(O::mand(live, O::ge(s, c(1.0))), O::lt(S, c(t.h)));
      const D s1 = O::add(s, c(1.0));
      const D next = O::sub(O::mul(S, c(t.slot_cos)), O::mul(C, c(t.slot_sin)));
      const M upper = O::mand(O::mand(live, O::lt(s1, count)), O::lt(O::neg(next), c(t.h)));
      if (!O::none(lower))
        sum = O::sel(lower, O::add(sum, O::mul(beamWeight(-1), value(O::sub(s, c(1.0)), b, lower))), sum);
      if (!O::none(upper)) sum = O::sel(upper, O::add(sum, O::mul(beamWeight(1), value(s1, b, upper))), sum);
    }
    out = O::sel(live, O::mul(sum, c(t.scale)), c(0.0));
    return true;
  }

  // Near cells (rho < rho1, not supersampled, not a full turn) into `out`:
  // CellKernels::nearInterval and nearSum. False when one of `lanes` is too near the
  // sensor for the asin series (the scalar walk then takes the group).
  bool near(D px, D py, D rho, M lanes, D& out) const {
    constexpr double kEdgeSlack = 1e-4;
    const D x = O::min(c(1.0), O::div(c(t.h), rho));
    if (!O::none(O::mand(lanes, O::gt(x, c(0.25))))) return false;  // the scalar walk's asin
    const D x2 = O::mul(x, x);
    D p = O::add(c(105.0 / 3456), O::mul(x2, c(945.0 / 42240)));
    p = O::add(c(15.0 / 336), O::mul(x2, p));
    p = O::add(c(3.0 / 40), O::mul(x2, p));
    p = O::add(c(1.0 / 6), O::mul(x2, p));
    p = O::add(c(1.0), O::mul(x2, p));
    const D alpha = O::mul(x, p);
    const D theta = O::sub(atan2(py, px), c(t.first_centre));
    const D lo = O::mul(O::sub(O::sub(theta, alpha), c(t.half_width)), c(t.inv_inc));
    const D hi = O::mul(O::add(O::add(theta, alpha), c(t.half_width)), c(t.inv_inc));
    const D lo_whole = O::floor(O::add(lo, c(0.5))), hi_whole = O::floor(O::add(hi, c(0.5)));
    D ja = clamp(O::add(O::floor(lo), c(1.0)), 0.0, t.count);
    D jb = clamp(O::sub(O::neg(O::floor(O::neg(hi))), c(1.0)), -1.0, t.count - 1.0);
    const D count = c(static_cast<double>(t.count));
    const M lo_edge = O::mand(O::mand(O::lt(O::abs(O::sub(lo, lo_whole)), c(kEdgeSlack)), O::ge(lo_whole, c(0.0))),
                              O::lt(lo_whole, count));
    if (!O::none(lo_edge)) {
      const M pos = O::gt(weightRaw(lo_whole, px, py), c(0.0));
      ja = O::sel(lo_edge, O::sel(pos, lo_whole, O::add(lo_whole, c(1.0))), ja);
    }
    const M hi_edge = O::mand(O::mand(O::lt(O::abs(O::sub(hi, hi_whole)), c(kEdgeSlack)), O::ge(hi_whole, c(0.0))),
                              O::lt(hi_whole, count));
    if (!O::none(hi_edge)) {
      const M pos = O::gt(weightRaw(hi_whole, px, py), c(0.0));
      jb = O::sel(hi_edge, O::sel(pos, hi_whole, O::sub(hi_whole, c(1.0))), jb);
    }
    const D u = O::mul(O::sub(rho, c(t.r0)), c(t.inv_dr));
    const Box b = radialBox(u);
    D sum = c(0.0);
    sum = O::sel(O::le(ja, jb), O::add(sum, term(ja, px, py, b)), sum);
    sum = O::sel(O::gt(jb, ja), O::add(sum, term(jb, px, py, b)), sum);
    const D ja1 = O::add(ja, c(1.0));
    const M run = O::gt(jb, ja1);
    if (!O::none(run)) {
      // Clamped so that every lane's gathers stay inside the tables.
      const D j0 = clamp(ja1, 0.0, t.count), j1 = clamp(jb, 0.0, t.count);
      const D dx = O::sub(gatherX(t.edge_sum, j1), gatherX(t.edge_sum, j0));
      const D dy = O::sub(gatherY(t.edge_sum, j1), gatherY(t.edge_sum, j0));
      const D w_run = O::sub(O::mul(dx, py), O::mul(dy, px));
      const D boxes = O::sub(runCum(j0, j1, O::add(u, c(t.hu))), runCum(j0, j1, O::sub(u, c(t.hu))));
      const D recip = O::gather(t.reciprocal, O::index(clamp(O::sub(O::sub(jb, ja), c(1.0)), 0.0, t.count)));
      sum = O::sel(run, O::add(sum, O::mul(O::mul(w_run, boxes), recip)), sum);
    }
    out = O::mul(sum, c(t.scale));
    return true;
  }
  // beamWeight without the max(0, .): CellKernels::positive compares it with 0.
  D weightRaw(D j_raw, D px, D py) const {
    const D j = clamp(j_raw, 0.0, t.count - 1.0);
    return O::add(O::min(c(t.h), cross(t.lo_edge, j, px, py)), O::min(c(t.h), O::neg(cross(t.hi_edge, j, px, py))));
  }
  D gatherX(const double* table, D j) const { return O::gather(table, O::index(O::add(j, j))); }
  D gatherY(const double* table, D j) const { return O::gather(table, O::index(O::add(O::add(j, j), c(1.0)))); }

  // CellKernels::pointValue for W points (the supersampled cells' lattice).
  D pointValues(D x, D y) const {
    constexpr double kTwoPi = 2.0 * 3.14159265358979323846;
    const D count = c(static_cast<double>(t.count));
    const D rho = O::sqrt(O::add(O::mul(x, x), O::mul(y, y)));
    M live = O::gt(rho, c(t.r0));
    D theta = atan2(y, x);
    const D f = O::div(O::sub(theta, c(t.slot0)), c(t.inc));
    live = O::mand(live, O::mand(O::ge(f, c(0.0)), O::le(f, count)));
    D j = O::floor(O::max(f, c(0.0)));  // f >= 0: the scalar truncation
    const M seam = O::ge(j, count);     // f == count
    if (!t.wrap) live = O::mandnot(live, seam);
    j = O::sel(seam, c(0.0), j);
    theta = O::sel(seam, O::sub(theta, c(kTwoPi)), theta);
    if (t.check_aperture) {
      const D off = O::abs(O::sub(theta, O::add(c(t.first_centre), O::mul(j, c(t.inc)))));
      live = O::mandnot(live, O::gt(off, c(t.half_width + 1e-12)));
    }
    const D v = O::mul(O::sub(rho, c(t.r0)), c(t.inv_dr));
    D i = O::floor(O::max(v, c(-1.0)));
    i = O::sel(O::mand(O::ge(v, c(0.0)), O::le(v, i)), O::sub(i, c(1.0)), i);  // cell i covers ]i, i+1]
    live = O::mand(live, O::ge(i, c(0.0)));
    // Past a beam's cells its copy holds zeros (the scalar walk's i >= cells).
    const D at = O::add(O::add(O::mul(O::min(j, c(t.count - 1.0)), c(static_cast<double>(t.beam_stride))),
                               O::min(O::max(i, c(0.0)), c(t.beam_stride - 3.0))),
                        c(1.0));
    D v0, v1;
    O::pair(t.padded, O::index(at), live, v0, v1);
    return O::sel(live, v0, c(0.0));
  }
  // CellKernels::nearValue: the lattice a row of points at a time, W at once, summed in
  // the scalar order (bit for bit).
  float superValue(double px, double py, double rho) const {
    const double dx = t.dx, h = t.h, dr = t.dr;
    const double rho_min = rho - h * 1.41421356237309504880 > 0.5 * h ? rho - h * 1.41421356237309504880 : 0.5 * h;
    const double a1 = __builtin_sqrt(dx * dx / ((rho > h ? rho : h) * dr * t.inc));
    const double a2 = dx / (rho_min * 2.0 * t.half_width), a3 = dx / dr;
    double want = a1;
    if (want < a2) want = a2;
    if (want < a3) want = a3;
    double mc = __builtin_ceil(want);
    mc = mc < 1.0 ? 1.0 : (static_cast<double>(t.max_samples) < mc ? static_cast<double>(t.max_samples) : mc);
    const int m = static_cast<int>(mc);
    double sum = 0.0;
    alignas(64) double vals[W];
    for (int a = 0; a < m; ++a) {
      const double fy = (a + 0.5) / m - 0.5;
      const D fyx = O::mul(c(fy), c(t.ey_x)), fyy = O::mul(c(fy), c(t.ey_y));
      for (int b0 = 0; b0 < m; b0 += W) {
        const D fx = O::sub(O::div(O::add(O::add(c(static_cast<double>(b0)), O::iota()), c(0.5)), c(static_cast<double>(m))),
                            c(0.5));
        const D x = O::add(O::add(c(px), O::mul(fx, c(t.ex_x))), fyx);
        const D y = O::add(O::add(c(py), O::mul(fx, c(t.ex_y))), fyy);
        O::storeD(vals, pointValues(x, y));
        for (int b = b0; b < m && b < b0 + W; ++b) sum += vals[b - b0];
      }
    }
    return static_cast<float>(sum / (m * m));
  }

  void fill(const tessera::cpu::LaneRow& row) const {
    const D ex_x = c(t.ex_x), ex_y = c(t.ex_y), p0x = c(row.p0x), p0y = c(row.p0y);
    for (int64_t i0 = row.begin; i0 < row.end; i0 += W) {
      const int n = row.end - i0 < W ? static_cast<int>(row.end - i0) : W;
      float* dst = row.dst + (i0 - row.begin);
      const M valid = O::firstN(n);
      const D di = O::add(c(static_cast<double>(i0)), O::iota());
      const D px = O::add(p0x, O::mul(di, ex_x)), py = O::add(p0y, O::mul(di, ex_y));
      const D r2 = O::add(O::mul(px, px), O::mul(py, py));
      const D rho = O::sqrt(r2);
      const M outside_disc = O::ge(r2, c(t.near_r2));
      const M far_cell = O::mand(outside_disc, O::ge(rho, c(t.rho1)));
      const M far_lanes = O::mand(valid, far_cell);
      const M near_lanes = O::mand(O::mandnot(valid, far_cell), outside_disc);
      const M disc_lanes = O::mandnot(valid, outside_disc);
      D far_v = c(0.0), near_v = c(0.0);
      bool done = true;
      if (!O::none(far_lanes)) done = far(px, py, rho, far_lanes, far_v);
      // Near cells: not for a full turn (its seam: the scalar walk).
      if (done && !O::none(near_lanes)) done = !t.wrap && near(px, py, rho, near_lanes, near_v);
      if (!done) {
        row.scalar(row.walk, row.r, i0, i0 + n, dst);
        continue;
      }
      const D v = O::sel(far_cell, far_v, near_v);
      if (O::none(disc_lanes)) {
        O::store(dst, v, n);
        continue;
      }
      // The supersampled cells next to the sensor, lane by lane.
      alignas(64) double xs[W], ys[W], rs[W], out[W];
      O::storeD(xs, px), O::storeD(ys, py), O::storeD(rs, rho), O::storeD(out, v);
      const D disc_sel = O::sel(disc_lanes, c(1.0), c(0.0));
      alignas(64) double is_disc[W];
      O::storeD(is_disc, disc_sel);
      for (int k = 0; k < n; ++k) {
        if (is_disc[k] != 0.0) {
          dst[k] = superValue(xs[k], ys[k], rs[k]);
        } else {
          dst[k] = static_cast<float>(out[k]);
        }
      }
    }
  }
};

}  // namespace lane_walk
