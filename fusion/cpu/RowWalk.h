#pragma once
// The walk along one row's candidate cells: per cell, which kernel of CellKernels gives
// its value. The beam containing a cell is tracked with cross products against the slot
// boundary directions (the angle along a line is monotonic), with one atan2 per row
// segment to (re)synchronise.
//
// At SimdLevel kAvx2 or kAvx512 the row is walked 4 or 8 cells at a time by the vector
// kernels (LaneWalk.h), which give the same values bit for bit and hand the groups they
// do not take back to the scalar walk.
#include <cstdint>

#include "fusion/cpu/BeamCopy.h"
#include "fusion/cpu/BeamTables.h"
#include "fusion/cpu/CellKernels.h"
#include "fusion/cpu/LaneTables.h"
#include "fusion/cpu/RowFrame.h"
#include "fusion/cpu/SimdLevel.h"

namespace tessera::cpu {

class RowWalk {
 public:
  // zero_r2: per slot s (index s + 1), the squared radius from which its cells are 0;
  // near_radius_m: cells whose centre is nearer are supersampled. `level` must be
  // resolved (not kBest) and supported by this CPU.
  RowWalk(const CellKernels& kernels, const RowFrame& frame, const double* zero_r2, double near_radius_m,
          const BeamTables& beams, const BeamCopy& copy, SimdLevel level);

  // The cells [begin, end) of row r (candidate cells only) into dst[0 .. end - begin).
  void fill(int64_t r, int64_t begin, int64_t end, float* dst) const;
  // The same, one cell at a time (the SSE2 level, and the groups the vector kernels
  // hand back).
  void fillScalar(int64_t r, int64_t begin, int64_t end, float* dst) const;

  // The level the rows are walked at (kSse2 where the vector kernels cannot take this
  // warp: grid cells wider than radial cells, tables past 32-bit indices).
  SimdLevel level() const { return level_; }

 private:
  const CellKernels& k_;
  const RowFrame& frame_;
  const double* zero_r2_;
  double near_r2_;
  double rho1_bound2_;  // r2 below it may have rho < rho1
  SimdLevel level_;
  LaneTables lanes_;
};

}  // namespace tessera::cpu
