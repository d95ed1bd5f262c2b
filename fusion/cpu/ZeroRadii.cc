#include "fusion/cpu/ZeroRadii.h"

#include <algorithm>
#include <cmath>

namespace tessera::cpu {

void ZeroRadii::build(const BeamTables& beams, const CellScale& scale, double near_floor_m) {
  const int count = beams.count;
  const std::vector<double>& reach = beams.reach;
  zero_r2.resize(count + 2);
  extra_slots = 1;
  if (beams.wraps()) {
    for (int s = -1; s <= count; ++s) {
      double r = 0.0;
      for (int j = s - 1; j <= s + 1; ++j) r = std::max(r, reach[beams.wrapped(j)]);
      zero_r2[s + 1] = std::max(scale.rho1 * scale.rho1, r * r);
    }
    return;
  }
  reach_limit.clear();  // L(d) for d = 2, 3, ... while it matters
  for (int d = 2; d <= count + 1; ++d) {
    const double a = (d - 1) * beams.inc;
    if (a >= 0.5 * M_PI) break;
    const double l = scale.h / std::sin(a) * (1.0 + 1e-9) + 1e-12;  // rounded up
    if (l < near_floor_m) break;
    reach_limit.push_back(l);
  }
  const int d_max = 1 + static_cast<int>(reach_limit.size());
  // Near the sensor a cell up to d_max slots outside the field of view still touches
  // its edge beam: the polygon gets that many slots beyond each edge.
  extra_slots = d_max;
  slot_zero.resize(static_cast<size_t>(count + 2 * extra_slots));
  for (int s = -extra_slots; s < count + extra_slots; ++s) {
    double z = 0.0;
    for (int j = std::max(0, s - 1); j <= std::min(count - 1, s + 1); ++j) z = std::max(z, reach[j]);
    for (int d = 2; d <= d_max; ++d) {
      const double l = reach_limit[d - 2];
      if (l <= z) break;  // L falls with d: no further beam can raise z
      if (s - d >= 0 && s - d < count) z = std::max(z, std::min(reach[s - d], l));
      if (s + d >= 0 && s + d < count) z = std::max(z, std::min(reach[s + d], l));
    }
    slot_zero[static_cast<size_t>(s + extra_slots)] = z;
  }
  // The walk's slots: -1 stands for every slot before the first (their bounds only
  // fall with the distance), count for every one after.
  for (int s = -1; s <= count; ++s) {
    const double z = slotZero(s);
    zero_r2[s + 1] = z * z;
  }
}

}  // namespace tessera::cpu
