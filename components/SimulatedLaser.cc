#include "components/SimulatedLaser.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "core/Check.h"

namespace tessera {
namespace {

Error Invalid(const std::string& message) {
  return MakeError(ErrorKind::kInvalidArgument, "SimulatedLaserOptions: " + message);
}

// The float a consumer will read back must compare >= the double maximum, else a
// no-return would look like a hit just short of it.
float NoReturnReading(double max_range_m) {
  float f = static_cast<float>(max_range_m);
  if (static_cast<double>(f) < max_range_m) f = std::nextafter(f, std::numeric_limits<float>::infinity());
  return f;
}

}  // namespace

Status SimulatedLaserOptions::validate() const {
  if (beam_count <= 0 || beam_count > 65535)
    return Invalid("beam_count must be in 1..65535, got " + std::to_string(beam_count));
  if (!std::isfinite(first_angle_rad) || !std::isfinite(angle_increment_rad))
    return Invalid("first_angle_rad and angle_increment_rad must be finite");
  if (!(std::abs(angle_increment_rad) > 1e-9))
    return Invalid("angle_increment_rad must be non-zero (it is also each beam's aperture)");
  if (std::abs(angle_increment_rad) * (beam_count - 1) > 2.0 * std::numbers::pi + 1e-6)
    return Invalid("beams span more than a full turn (|angle_increment_rad| * (beam_count - 1) > 2 pi)");
  if (std::abs(angle_increment_rad) > std::numbers::pi)
    return Invalid("|angle_increment_rad| must be at most pi");
  if (!std::isfinite(sigma_m) || sigma_m < 0.0)
    return Invalid("sigma_m must be finite and >= 0, got " + std::to_string(sigma_m));
  if (!std::isfinite(max_range_m) || !(max_range_m > 0.0))
    return Invalid("max_range_m must be finite and > 0, got " + std::to_string(max_range_m));
  if (!std::isfinite(min_range_m) || min_range_m < 0.0 || !(min_range_m < max_range_m))
    return Invalid("min_range_m must be finite, >= 0 and < max_range_m, got " + std::to_string(min_range_m));
  if (!std::isfinite(resolution_m) || resolution_m < 0.0 || resolution_m > max_range_m)
    return Invalid("resolution_m must be finite and in [0, max_range_m] (0 = no rounding), got " +
                   std::to_string(resolution_m));
  return geometry().validate();
}

BeamGeometry SimulatedLaserOptions::geometry() const {
  BeamGeometry g;
  g.first_angle_rad = first_angle_rad;
  g.angle_increment_rad = angle_increment_rad;
  g.beam_count = beam_count;
  g.beam_aperture_rad = std::abs(angle_increment_rad);
  return g;
}

SimulatedLaser::SimulatedLaser(const SimWorld& world, SimulatedLaserOptions options, Pose2 T_vehicle_sensor)
    : world_(&world),
      options_(std::move(options)),
      T_vehicle_sensor_(T_vehicle_sensor),
      rng_(options_.seed),
      noise_(0.0, 1.0) {
  TESSERA_CHECK(options_.validate().ok());
  TESSERA_CHECK(T_vehicle_sensor_.isFinite());
}

Expected<SimulatedLaser> SimulatedLaser::Create(const SimWorld& world, SimulatedLaserOptions options,
                                                Pose2 T_vehicle_sensor) {
  if (Status s = options.validate(); !s) return s.error();
  if (!T_vehicle_sensor.isFinite()) return Invalid("T_vehicle_sensor must be finite");
  return SimulatedLaser(world, std::move(options), T_vehicle_sensor);
}

LaserScan SimulatedLaser::scan(const Pose2& T_world_vehicle, double stamp_s) {
  TESSERA_CHECK(T_world_vehicle.isFinite());
  const SimulatedLaserOptions& o = options_;
  LaserScan out;
  out.stamp_s = stamp_s;
  out.geometry = o.geometry();
  out.min_range_m = o.min_range_m;
  out.max_range_m = o.max_range_m;
  out.T_world_vehicle = T_world_vehicle;
  out.T_vehicle_sensor = T_vehicle_sensor_;
  out.ranges_m.resize(static_cast<size_t>(o.beam_count));

  const Pose2 T_world_sensor = T_world_vehicle * T_vehicle_sensor_;
  const Eigen::Vector2d origin = T_world_sensor.translation();
  const float no_return = NoReturnReading(o.max_range_m);
  for (int b = 0; b < o.beam_count; ++b) {
    const double a = T_world_sensor.yaw_rad + out.geometry.angleOf(b);
    const std::optional<double> hit = world_->castRay(origin, Eigen::Vector2d(std::cos(a), std::sin(a)), o.max_range_m);
    // Draw for every beam, hit or not, so beam b's noise does not depend on the world.
    const double noise = o.sigma_m > 0.0 ? o.sigma_m * noise_(rng_) : 0.0;
    if (!hit) {
      out.ranges_m[static_cast<size_t>(b)] = no_return;
      continue;
    }
    double r = std::clamp(*hit + noise, 0.0, o.max_range_m);
    if (o.resolution_m > 0.0) r = std::min(std::round(r / o.resolution_m) * o.resolution_m, o.max_range_m);
    // A noisy hit pushed to the maximum is indistinguishable from no return, as on the real sensor.
    out.ranges_m[static_cast<size_t>(b)] = r >= o.max_range_m ? no_return : static_cast<float>(r);
  }
  return out;
}

const char* ToString(Corner corner) {
  switch (corner) {
    case Corner::kFrontLeft: return "front_left";
    case Corner::kRearLeft: return "rear_left";
    case Corner::kRearRight: return "rear_right";
    case Corner::kFrontRight: return "front_right";
  }
  return "unknown";
}

std::array<Pose2, 4> CornerMounts(double length_m, double width_m) {
  TESSERA_CHECK(std::isfinite(length_m) && std::isfinite(width_m) && length_m > 0.0 && width_m > 0.0);
  const double hl = 0.5 * length_m, hw = 0.5 * width_m;
  const double q = std::numbers::pi / 4.0;
  std::array<Pose2, 4> mounts;
  mounts[static_cast<size_t>(Corner::kFrontLeft)] = {hl, hw, q};
  mounts[static_cast<size_t>(Corner::kRearLeft)] = {-hl, hw, 3.0 * q};
  mounts[static_cast<size_t>(Corner::kRearRight)] = {-hl, -hw, -3.0 * q};
  mounts[static_cast<size_t>(Corner::kFrontRight)] = {hl, -hw, -q};
  return mounts;
}

}  // namespace tessera
