#include "fusion/cpu/CandidateRows.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tessera::cpu {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Open interval of the row parameter t (t = cell index along the row).
struct Span {
  double lo, hi;
  bool empty() const { return !(lo < hi); }
};
Span Intersect(Span a, Span b) { return {std::max(a.lo, b.lo), std::min(a.hi, b.hi)}; }
// Where f0 + t * f1 > c.
Span Above(double f0, double f1, double c) {
  if (f1 > 0) return {(c - f0) / f1, kInf};
  if (f1 < 0) return {-kInf, (c - f0) / f1};
  return f0 > c ? Span{-kInf, kInf} : Span{kInf, -kInf};
}

}  // namespace

CandidateRows::CandidateRows(const RowFrame& frame, double fov_rad, double near_clip_r, const StarPolygon* polygon,
                             double far_clip_r)
    : frame_(frame),
      fov_(fov_rad),
      fov_cw_(Dir(-0.5 * fov_rad)),
      fov_ccw_(Dir(0.5 * fov_rad)),
      clip_margin_(frame.dx * M_SQRT2 + 1e-9),  // a cell whose square can touch the edge stays in
      near_clip_r_(near_clip_r),
      far_clip_r_(far_clip_r),
      polygon_(polygon) {}

int64_t CandidateRows::toIndex(double t) const {
  return static_cast<int64_t>(std::floor(std::clamp(t, -2.0, static_cast<double>(frame_.width) + 2.0)));
}

void CandidateRows::clipDisc(double p0x, double p0y, double radius, std::vector<Range>& out) const {
  const double dx = frame_.dx;
  const Vec& ex = frame_.ex;
  const double a = dx * dx, b = p0x * ex.x + p0y * ex.y, c = p0x * p0x + p0y * p0y - radius * radius;
  const double disc = b * b - a * c;
  if (disc <= 0.0) return;
  const double tc = -b / a, half = std::sqrt(disc) / a;
  Span keep{tc - half, tc + half};
  Span gap{kInf, -kInf};
  if (fov_ <= M_PI) {
    keep = Intersect(keep, Above(Cross(fov_cw_, p0x, p0y), Cross(fov_cw_, ex.x, ex.y), -clip_margin_));
    keep = Intersect(keep, Above(-Cross(fov_ccw_, p0x, p0y), -Cross(fov_ccw_, ex.x, ex.y), -clip_margin_));
  } else {  // the gap behind the sensor is the convex part
    gap = Intersect(Above(Cross(fov_ccw_, p0x, p0y), Cross(fov_ccw_, ex.x, ex.y), clip_margin_),
                    Above(-Cross(fov_cw_, p0x, p0y), -Cross(fov_cw_, ex.x, ex.y), clip_margin_));
  }
  if (keep.empty()) return;
  const int64_t w = frame_.width;
  Range r{std::max<int64_t>(0, toIndex(keep.lo)), std::min<int64_t>(w, toIndex(keep.hi) + 2)};
  if (!gap.empty()) {  // drop only cells strictly inside the gap
    const int64_t g0 = toIndex(gap.lo + 1.0) + 1, g1 = toIndex(gap.hi - 1.0) + 1;
    if (g0 < g1) {
      out.push_back({std::max(g1, r[0]), r[1]});
      r[1] = std::min(g0, r[1]);
    }
  }
  out.push_back(r);
}

void CandidateRows::ranges(int64_t r, std::vector<Range>& out, std::vector<double>& xs) const {
  const Eigen::Vector2d c0 = frame_.origin(r);
  const double p0x = c0.x(), p0y = c0.y();
  out.clear();
  clipDisc(p0x, p0y, near_clip_r_, out);
  if (polygon_ != nullptr) {
    polygon_->crossings(r, xs);
    const int64_t w = frame_.width;
    for (size_t k = 0; k + 1 < xs.size(); k += 2) {
      const Range rg{std::max<int64_t>(0, toIndex(xs[k])), std::min<int64_t>(w, toIndex(xs[k + 1]) + 2)};
      if (rg[0] < rg[1]) out.push_back(rg);
    }
  } else {
    clipDisc(p0x, p0y, far_clip_r_, out);
  }
  std::sort(out.begin(), out.end());
  size_t kept = 0;
  for (const Range& rg : out) {
    if (rg[0] >= rg[1]) continue;
    if (kept > 0 && rg[0] <= out[kept - 1][1]) {
      out[kept - 1][1] = std::max(out[kept - 1][1], rg[1]);
    } else {
      out[kept++] = rg;
    }
  }
  out.resize(kept);
}

}  // namespace tessera::cpu
