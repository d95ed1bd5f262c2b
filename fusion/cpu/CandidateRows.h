#pragma once
// Candidate cells of each row, a superset of those that can be non-zero:
//  (a) the supersampled disc next to the sensor, clipped to the field of view;
//  (b) the star polygon of the zero radii (StarPolygon), scan-converted per row.
// Where slots are too wide for chords, or the polygon would wrap a full turn, (b) is
// the clipped disc of the largest reach instead. Only candidate cells are walked: the
// rest of a dense patch is zero-filled, and sparse output holds the candidates alone.
#include <array>
#include <cstdint>
#include <vector>

#include "fusion/cpu/RowFrame.h"
#include "fusion/cpu/StarPolygon.h"
#include "fusion/cpu/Vec.h"

namespace tessera::cpu {

using Range = std::array<int64_t, 2>;  // [begin, end) cell indices of a row

class CandidateRows {
 public:
  // fov_rad: the field of view, edge to edge; polygon: null for the far disc of
  // radius far_clip_r (m).
  CandidateRows(const RowFrame& frame, double fov_rad, double near_clip_r, const StarPolygon* polygon,
                double far_clip_r);
  // One row's candidate cells: sorted, disjoint ranges. (Gaps between them must stay
  // out: the row walk is only valid on candidate cells, which is what makes the cells
  // outside the field of view 0.) xs is scratch.
  void ranges(int64_t r, std::vector<Range>& out, std::vector<double>& xs) const;

 private:
  // Cells of a row (first centre p0, FOV frame) within `radius` and the field of view.
  void clipDisc(double p0x, double p0y, double radius, std::vector<Range>& out) const;
  int64_t toIndex(double t) const;

  const RowFrame& frame_;
  double fov_;
  Vec fov_cw_, fov_ccw_;
  double clip_margin_;
  double near_clip_r_, far_clip_r_;
  const StarPolygon* polygon_;
};

}  // namespace tessera::cpu
