#pragma once
// What the vector row kernels (LaneWalk.h) read of one warp, as plain numbers and
// pointers into the scan's tables, and the row they are to fill.
//
// Built in the baseline translation units (RowWalk) and read by the per-level ones
// (LaneWalkAvx2.cc, LaneWalkAvx512.cc), which are compiled for their instruction set
// and so must not share inline code with the rest of the program: an inline function
// or template instantiated there could be the copy the linker keeps for every caller,
// and an AVX-512 instruction would then run on a CPU without it. So this header holds
// data only, and a kernel that cannot take a group of cells hands it back through a
// plain function pointer to the scalar walk.
#include <cstdint>

namespace tessera::cpu {

struct LaneTables {
  // Cell classes (RowWalk): nearer than near_r2 supersampled, nearer than rho1 the near
  // sum, else at most three beams.
  double near_r2 = 0.0;
  double rho1 = 0.0;
  // CellScale and the beam frame (CellKernels).
  double h = 0.0, r0 = 0.0, inv_dr = 0.0, hu = 0.0, scale = 0.0;
  double inc = 0.0, inv_inc = 0.0, slot0 = 0.0, first_centre = 0.0, half_width = 0.0;
  int count = 0;
  bool wrap = false;
  // Far cells' edges as rotations from a cell's slot boundary s (LaneWalk.h): per beam
  // s + o, o = -1, 0, 1, its clockwise and counter-clockwise edges lie delta past that
  // boundary, delta = (o + 1/2) inc -+ half_width; entry 2 (o + 1) and 2 (o + 1) + 1.
  double edge_cos[6] = {}, edge_sin[6] = {};
  double slot_cos = 1.0, slot_sin = 0.0;  // one slot
  bool short_series = false;              // slots of at most 0.02 rad: shorter sine and cosine series

  // Tables: directions as (x, y) pairs.
  const double* slot = nullptr;        // count + 1 slot boundaries
  const double* zero_r2 = nullptr;     // per slot s (index s + 1): squared radius from which its cells are 0
  const double* lo_edge = nullptr;     // per beam: clockwise edge ray
  const double* hi_edge = nullptr;     // per beam: counter-clockwise edge ray
  const float* padded = nullptr;       // beam j's cells from j * beam_stride + 1, a 0 before and zeros after
  int32_t beam_stride = 3;
  const double* edge_sum = nullptr;    // count + 1 running sums of lo_edge - hi_edge
  const double* reciprocal = nullptr;  // 1 / n, n = 0..count
  const double* sat = nullptr;         // near summed-area table, (count + 1) columns of `stride`
  int32_t stride = 0;
  int near_cells = 1;
  // One cell east along a row and one north, in the field-of-view frame.
  double ex_x = 0.0, ex_y = 0.0, ey_x = 0.0, ey_y = 0.0;
  // The supersampled cells' lattice (CellKernels::nearValue).
  double dx = 0.0, dr = 0.0;
  int max_samples = 1;
  bool check_aperture = false;  // beam footprints narrower than their slots
};

// The scalar walk of cells [begin, end) of row `r` into dst[0 .. end - begin).
using ScalarRowFill = void (*)(const void* walk, int64_t r, int64_t begin, int64_t end, float* dst);

struct LaneRow {
  const LaneTables* tables = nullptr;
  ScalarRowFill scalar = nullptr;
  const void* walk = nullptr;  // passed back to `scalar`
  int64_t r = 0;
  double p0x = 0.0, p0y = 0.0;  // centre of the row's cell 0 in the field-of-view frame
  int64_t begin = 0, end = 0;
  float* dst = nullptr;  // cells [begin, end)
};

// The row kernels of each level; each gives the scalar walk's values bit for bit.
void FillRowAvx2(const LaneRow& row);
void FillRowAvx512(const LaneRow& row);

}  // namespace tessera::cpu
