#pragma once
// Zero radius of each slot s, Z_s: a cell centred in slot s at rho gets a positive weight
// from beam j, d = |s - j| slots away, only if rho < L(d): L is unbounded for d <= 1;
// for d >= 2 the beam's nearer edge is at least (d - 1) slots round from the centre,
// which must be within dx/2 of it, so L(d) = (dx/2) / sin((d - 1) inc), and 0 once
// (d - 1) inc >= pi/2 (a beam that far round has a negative weight). And beam j is 0
// beyond reach_j. So Z_s = max_j min(reach_j, L(d)).
//
// This is what lets the candidate polygon follow the walls near the sensor, where a
// cell spans many beams (walking the whole disc of radius rho1 would walk what lies
// behind a corridor's walls). Terms below the radius of the supersampled disc do not
// matter (it is walked anyway). Full turns keep the simpler bound (the disc of rho1).
#include <cstddef>
#include <vector>

#include "fusion/cpu/BeamTables.h"
#include "fusion/cpu/CellScale.h"

namespace tessera::cpu {

struct ZeroRadii {
  std::vector<double> zero_r2;      // index s+1: a cell of slot s at rho^2 >= this is 0
  std::vector<double> slot_zero;    // index s + extra_slots: the zero radius (m) of slot s, polygon slots
  std::vector<double> reach_limit;  // index d-2: no beam d >= 2 slots away weighs on a cell beyond this (m)
  int extra_slots = 1;              // slots of the candidate polygon beyond each edge of the field of view

  // Fills the tables for beams whose reach is set; near_floor_m is the radius of the
  // supersampled disc.
  void build(const BeamTables& beams, const CellScale& scale, double near_floor_m);
  // Z_s of a polygon slot s in -extra_slots .. count - 1 + extra_slots (not for full turns).
  double slotZero(int s) const { return slot_zero[static_cast<size_t>(s + extra_slots)]; }
};

}  // namespace tessera::cpu
