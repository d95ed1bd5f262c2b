#pragma once
// The walk along one row's candidate cells: per cell, which kernel of CellKernels gives
// its value. The beam containing a cell is tracked with cross products against the slot
// boundary directions (the angle along a line is monotonic), with one atan2 per row
// segment to (re)synchronise.
#include <cstdint>

#include "fusion/cpu/CellKernels.h"
#include "fusion/cpu/RowFrame.h"

namespace tessera::cpu {

class RowWalk {
 public:
  // zero_r2: per slot s (index s + 1), the squared radius from which its cells are 0;
  // near_radius_m: cells whose centre is nearer are supersampled.
  RowWalk(const CellKernels& kernels, const RowFrame& frame, const double* zero_r2, double near_radius_m)
      : k_(kernels),
        frame_(frame),
        zero_r2_(zero_r2),
        near_r2_(near_radius_m * near_radius_m),
        rho1_bound2_(kernels.s.rho1 * kernels.s.rho1 * (1.0 + 1e-9)) {}

  // The cells [begin, end) of row r (candidate cells only) into dst[0 .. end - begin).
  void fill(int64_t r, int64_t begin, int64_t end, float* dst) const;

 private:
  const CellKernels& k_;
  const RowFrame& frame_;
  const double* zero_r2_;
  double near_r2_;
  double rho1_bound2_;  // r2 below it may have rho < rho1
};

}  // namespace tessera::cpu
