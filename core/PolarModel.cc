#include "core/PolarModel.h"

#include <cmath>

#include "core/Check.h"

namespace tessera {

Status BeamGeometry::validate() const {
  if (beam_count <= 0 || beam_count > 65535)
    return MakeError(ErrorKind::kInvalidArgument, "beam_count must be in 1..65535, got " + std::to_string(beam_count));
  if (!std::isfinite(first_angle_rad) || !std::isfinite(angle_increment_rad) || !std::isfinite(beam_aperture_rad))
    return MakeError(ErrorKind::kInvalidArgument, "beam angles must be finite");
  if (beam_count > 1 && !(std::abs(angle_increment_rad) > 1e-9))
    return MakeError(ErrorKind::kInvalidArgument, "angle_increment_rad must be non-zero for several beams");
  if (std::abs(angle_increment_rad) * (beam_count - 1) > 2.0 * M_PI + 1e-6)
    return MakeError(ErrorKind::kInvalidArgument, "beams span more than a full turn");
  if (!(beam_aperture_rad > 0.0) || beam_aperture_rad > M_PI)
    return MakeError(ErrorKind::kInvalidArgument, "beam_aperture_rad must be in ]0, pi]");
  return OkStatus();
}

Status RadialGeometry::validate() const {
  if (!std::isfinite(first_range_m) || first_range_m < 0.0)
    return MakeError(ErrorKind::kInvalidArgument, "first_range_m must be finite and >= 0");
  if (!std::isfinite(cell_m) || !(cell_m >= 1e-3) || cell_m > 10.0)
    return MakeError(ErrorKind::kInvalidArgument, "radial cell_m must be in [0.001, 10] m");
  if (cell_count <= 0 || cell_count > 65535)
    return MakeError(ErrorKind::kInvalidArgument, "cell_count must be in 1..65535, got " + std::to_string(cell_count));
  return OkStatus();
}

PolarModel::PolarModel(BeamGeometry beams, RadialGeometry radial)
    : beams_(beams), radial_(radial) {
  TESSERA_CHECK(beams_.beam_count > 0 && radial_.cell_count > 0);
  values_.assign(static_cast<size_t>(beams_.beam_count) * static_cast<size_t>(radial_.cell_count), 0.0f);
}

int PolarModel::extent(int b) const {
  const float* v = beam(b);
  int n = radial_.cell_count;
  while (n > 0 && v[n - 1] == 0.0f) --n;
  return n;
}

double PolarModel::informativeRange() const {
  int best = 0;
  for (int b = 0; b < beams_.beam_count; ++b) best = std::max(best, extent(b));
  return best == 0 ? 0.0 : radial_.first_range_m + best * radial_.cell_m;
}

}  // namespace tessera
