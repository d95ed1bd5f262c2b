#pragma once
// The grid cell against the model's cells: the constants every stage of a warp shares.
#include <algorithm>
#include <cmath>

#include "core/PolarModel.h"
#include "fusion/cpu/BeamTables.h"

namespace tessera::cpu {

struct CellScale {
  double dx;       // grid cell side (m)
  double h;        // dx / 2
  double r0;       // first range (m)
  double dr;       // radial cell (m)
  double inv_dr;   // 1 / dr
  double hu;       // half the cell, in radial cells
  double sin_inc;  // sin of the beam slot (at most a quarter turn)
  double rho1;     // beyond it a cell's footprint spans at most its own slot and the two beside it
  // The radial box of a cell spans more than one radial cell (grid cells wider than
  // radial ones): the beams need prefix sums.
  bool wideBox() const { return !(hu <= 0.5); }

  static CellScale Of(const BeamTables& beams, const RadialGeometry& rg, double cell_m) {
    CellScale s;
    s.dx = cell_m;
    s.h = 0.5 * cell_m;
    s.r0 = rg.first_range_m;
    s.dr = rg.cell_m;
    s.inv_dr = 1.0 / rg.cell_m;
    s.hu = s.h * s.inv_dr;
    s.sin_inc = std::sin(std::min(beams.inc, 0.5 * M_PI));
    s.rho1 = beams.count > 1 ? s.h / s.sin_inc : 0.0;
    return s;
  }
};

}  // namespace tessera::cpu
