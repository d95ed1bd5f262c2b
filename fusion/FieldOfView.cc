#include "fusion/FieldOfView.h"

#include <algorithm>
#include <cmath>

namespace tessera {

FieldOfView FieldOfViewOf(const BeamGeometry& beams) {
  if (beams.beam_count <= 0) return {};
  const double a0 = beams.angleOf(0), a1 = beams.angleOf(beams.beam_count - 1);
  const double aperture = std::max(beams.beam_aperture_rad, 0.0);
  FieldOfView f;
  f.span_rad = std::min(std::abs(a1 - a0) + aperture, 2.0 * M_PI);
  // A full turn has no edge: any start will do, and the first beam's is the natural one.
  f.first_angle_rad = f.span_rad >= 2.0 * M_PI ? a0 : std::min(a0, a1) - 0.5 * aperture;
  return f;
}

}  // namespace tessera
