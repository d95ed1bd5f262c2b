#pragma once
// The candidate polygon: over slots -extra..count-1+extra, slot s out to Z_s + dx (its
// zero radius; vertices pushed out by 1/cos(inc/2) so each chord lies outside its arc),
// with the sensor as a vertex. A cell outside it is 0. Its edges are bucketed by row
// block so that a row meets only the edges that can cross it.
#include <cstdint>
#include <vector>

#include "core/Pose2.h"
#include "core/WorldGrid.h"
#include "fusion/cpu/BeamTables.h"
#include "fusion/cpu/Vec.h"
#include "fusion/cpu/ZeroRadii.h"

namespace tessera::cpu {

class StarPolygon {
 public:
  void clear() { poly_.clear(); }
  // The polygon in the cell coordinates of `region` (cell (min_x + i, min_y + r) has
  // its centre at (i, r)), edges bucketed by blocks of rows_per_block rows.
  void build(const BeamTables& beams, const ZeroRadii& zero, const Pose2& T_world_fov, const CellBounds& region,
             double dx, int64_t rows_per_block);
  // Where the polygon's edges cross row r's centre line, sorted: the inside is between
  // crossings 0 and 1, 2 and 3, ...
  void crossings(int64_t r, std::vector<double>& xs) const;

 private:
  std::vector<Vec> poly_;
  std::vector<int> block_start_, block_edges_;  // edges by row block (CSR)
  int64_t per_ = 1;
};

}  // namespace tessera::cpu
