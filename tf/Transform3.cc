#include "tf/Transform3.h"

#include <cmath>
#include <string>

namespace tessera {

Expected<Transform3> MakeTransform3(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation_m) {
  if (!rotation.coeffs().allFinite())
    return MakeError(ErrorKind::kInvalidArgument, "transform rotation is not finite (NaN or infinite quaternion)");
  if (!translation_m.allFinite()) return MakeError(ErrorKind::kInvalidArgument, "transform translation is not finite");
  const double squared_norm = rotation.squaredNorm();
  if (!(std::abs(squared_norm - 1.0) <= kUnitQuaternionSquaredNormTolerance))
    return MakeError(ErrorKind::kInvalidArgument, "transform rotation is not a unit quaternion (squared norm " +
                                                      std::to_string(squared_norm) + ", must be within " +
                                                      std::to_string(kUnitQuaternionSquaredNormTolerance) + " of 1)");
  return Transform3{rotation.normalized(), translation_m};
}

Transform3 Interpolate(const Transform3& a, const Transform3& b, double fraction) {
  return {a.rotation.slerp(fraction, b.rotation), (1.0 - fraction) * a.translation_m + fraction * b.translation_m};
}

}  // namespace tessera
