#include "fusion/cpu/StarPolygon.h"

#include <algorithm>
#include <cmath>

namespace tessera::cpu {

void StarPolygon::build(const BeamTables& beams, const ZeroRadii& zero, const Pose2& T_world_fov,
                        const CellBounds& region, double dx, int64_t rows_per_block) {
  const int count = beams.count;
  const int extra_slots = zero.extra_slots;
  const double slot0 = beams.first_centre - 0.5 * beams.inc;
  const int64_t rows = region.max_y - region.min_y;
  const int64_t per = rows_per_block;
  const int64_t blocks = (rows + per - 1) / per;
  per_ = per;
  poly_.clear();
  const double push = 1.0 / std::cos(0.5 * beams.inc);
  // FOV frame -> patch cell coordinates.
  const Eigen::Matrix2d R_world_fov = T_world_fov.rotation();
  const Eigen::Vector2d t_world_fov = T_world_fov.translation();
  auto add = [&](const Vec& dir, double radius) {
    const Eigen::Vector2d w = R_world_fov * Eigen::Vector2d(radius * dir.x, radius * dir.y) + t_world_fov;
    poly_.push_back({w.x() / dx - 0.5 - region.min_x, w.y() / dx - 0.5 - region.min_y});
  };
  // Slot boundary b: the cached directions inside the field of view, computed outside.
  auto boundary = [&](int b) -> Vec { return b < 0 || b > count ? Dir(slot0 + b * beams.inc) : beams.slot()[b]; };
  add({1.0, 0.0}, 0.0);
  Vec lo = boundary(-extra_slots);
  for (int s = -extra_slots; s < count + extra_slots; ++s) {
    const double r = (zero.slotZero(s) + dx) * push;
    const Vec hi = boundary(s + 1);
    add(lo, r);
    add(hi, r);
    lo = hi;
  }
  // Edges by row block (CSR): an edge from a to b crosses rows ceil(min y) .. ceil(max y) - 1.
  const size_t n = poly_.size();
  auto edge_rows = [&](size_t e, int64_t& r0e, int64_t& r1e) {
    const Vec& a = poly_[e];
    const Vec& b = poly_[(e + 1) % n];
    const double lo = std::max(std::min(a.y, b.y), -1.0), hi = std::min(std::max(a.y, b.y), rows + 1.0);
    r0e = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(lo)));
    r1e = std::min<int64_t>(rows, static_cast<int64_t>(std::ceil(hi)));  // exclusive
  };
  block_start_.assign(blocks + 1, 0);
  for (size_t e = 0; e < n; ++e) {
    int64_t a, b;
    edge_rows(e, a, b);
    if (a >= b) continue;
    for (int64_t k = a / per; k <= (b - 1) / per; ++k) ++block_start_[k + 1];
  }
  for (int64_t k = 0; k < blocks; ++k) block_start_[k + 1] += block_start_[k];
  block_edges_.resize(block_start_[blocks]);
  std::vector<int> fill(block_start_.begin(), block_start_.end() - 1);
  for (size_t e = 0; e < n; ++e) {
    int64_t a, b;
    edge_rows(e, a, b);
    if (a >= b) continue;
    for (int64_t k = a / per; k <= (b - 1) / per; ++k) block_edges_[fill[k]++] = static_cast<int>(e);
  }
}

void StarPolygon::crossings(int64_t r, std::vector<double>& xs) const {
  xs.clear();
  const size_t n = poly_.size();
  const double y = static_cast<double>(r);
  for (int k = block_start_[r / per_]; k < block_start_[r / per_ + 1]; ++k) {
    const Vec& a = poly_[block_edges_[k]];
    const Vec& b = poly_[(block_edges_[k] + 1) % n];
    if ((a.y <= y && y < b.y) || (b.y <= y && y < a.y)) xs.push_back(a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y));
  }
  std::sort(xs.begin(), xs.end());
}

}  // namespace tessera::cpu
