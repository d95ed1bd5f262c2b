#pragma once
// Per beam, its informative cells (up to what the window can reach) copied into one
// buffer with a 0 before and zeros after, and when grid cells are wider than radial
// cells their prefix sums (in double: a difference of two large sums must still
// resolve a cell's value). One buffer for all beams, reused across scans: no per-beam
// allocation, and only the informative part of the model is read.
//
// Beam j's copy starts at j * beam_stride (the model's radial cells plus three), and
// everything past its cells is 0: the vector kernels address any beam's cell k as
// j * beam_stride + min(k, beam_stride - 3) + 1, with no per-beam table to gather. The
// buffer is kept across scans and only what the last scan of a beam wrote beyond this
// one's cells is cleared, so a scan costs its cells, not the buffer.
//
// For cells nearer than rho1 also a summed-area table: per radial cell k the sum over
// beams b < j of their cumulative sums at k. Past the longest beam every cumulative sum
// is constant: that bounds the table (and the kernels clamp to it), whatever rho1 is for
// very fine beams.
//
// The copy is where the model's memory is first read, and per beam it is independent:
// copyBeams() runs on the pool while the caller works out the candidate cells.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/PolarModel.h"
#include "fusion/cpu/BeamTables.h"
#include "fusion/cpu/CellScale.h"
#include "fusion/cpu/Vec.h"

namespace tessera::cpu {

struct BeamCopy {
  // What the inner loop reads per beam, packed into one cache line.
  struct Beam {
    Vec lo, hi;            // clockwise and counter-clockwise edge rays
    const double* prefix;  // prefix[k] = sum of the first k cells, k = 0..cells (null unless wide box)
    const float* padded;   // padded[k + 1] = cell k for k = -1..cells + 1 (0 outside)
    int cells;             // informative cells (>= 1; the rest are 0)
  };
  std::vector<Beam> beam;
  std::vector<size_t> offset;  // per beam: copied cells of the beams before it (count + 1; the prefix sums)
  size_t beam_stride = 3;      // floats from one beam's copy to the next
  // Every beam's cells with a 0 before and zeros after, beam_stride apart. Floats, as in the
  // model (exact): half the bytes of doubles, and the row walk reads them from every
  // beam, so the smaller table stays nearer the cores.
  std::vector<float> padded_values;
  std::vector<double> prefix_values;  // every beam's prefix sums (only for grid cells wider than radial ones)
  // Near summed-area table, beam-major: (count + 1) columns of (near_cells + 1); column j
  // holds, per radial cell k, the sum over beams b < j of their cumulative sums at k. A
  // near cell reads two columns at k and k + 1 (two cache lines), and building it is a
  // vector add of whole columns, beam after beam.
  std::vector<double> sat;
  int near_cells = 1;
  size_t stride = 2;  // one column of the table
  // Whether every index of padded_values and sat fits a 32-bit gather index.
  bool indexable32() const;

  // Offsets and buffer sizes (serial, one add per beam) for copies of at most
  // copy_limit cells a beam of a model of radial_cells cells; returns the number of
  // copyBeams() tasks.
  int64_t prepare(const BeamTables& beams, const CellScale& scale, int copy_limit, int radial_cells);
  // Copies one task's beams, their prefix sums and their columns of the table.
  void copyBeams(const PolarModel& model, const BeamTables& beams, int64_t task);
  // After every copyBeams(): the running sum over beams, column after column (on the
  // caller: a few vector adds, less than handing it to the pool).
  void sumColumns(int count);

 private:
  int copy_limit_ = 0;
  bool wide_box_ = false;
  std::vector<int> dirty_;  // per beam: floats past its leading 0 that may be non-zero
};

}  // namespace tessera::cpu
