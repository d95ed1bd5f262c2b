#pragma once
// A simulated planar laser range-finder in a SimWorld, by default a SICK LMS-291
// as the GPU paper used it (docs/models.md §2): 361 beams over 180 degrees, one per
// 0.5 degree, centimetric readings up to 81.91 m, sigma 0.027 m independent of range.
#include <array>
#include <cstdint>
#include <numbers>
#include <random>

#include "components/LaserScan.h"
#include "components/SimWorld.h"
#include "core/Expected.h"
#include "core/PolarModel.h"
#include "core/Pose2.h"

namespace tessera {

struct SimulatedLaserOptions {
  int beam_count = 361;
  double first_angle_rad = -std::numbers::pi / 2.0;  // beam 0, in the sensor frame (x forward, y left)
  double angle_increment_rad = std::numbers::pi / 360.0;
  double sigma_m = 0.027;       // Gaussian range noise; 0 gives exact (rounded) ranges
  double max_range_m = 81.91;   // also the no-return reading
  double min_range_m = 0.0;     // copied into the scan; readings below it are kept (consumers drop them)
  double resolution_m = 0.01;   // readings are rounded to multiples of this; 0 = no rounding
  uint64_t seed = 1;            // std::mt19937_64 seed: same seed, same scans

  Status validate() const;
  // The scan geometry; each beam's aperture is one angle increment (beams tile the field of view).
  BeamGeometry geometry() const;
};

class SimulatedLaser {
 public:
  // The world must outlive the laser. Options must validate (checked: use Create to
  // get an Error instead).
  SimulatedLaser(const SimWorld& world, SimulatedLaserOptions options, Pose2 T_vehicle_sensor);
  static Expected<SimulatedLaser> Create(const SimWorld& world, SimulatedLaserOptions options, Pose2 T_vehicle_sensor);
  // The laser keeps a pointer to the world: a temporary world would dangle.
  SimulatedLaser(SimWorld&&, SimulatedLaserOptions, Pose2) = delete;
  static Expected<SimulatedLaser> Create(SimWorld&&, SimulatedLaserOptions, Pose2) = delete;

  // One scan taken with the vehicle at T_world_vehicle. Each beam is cast exactly along
  // its centre angle; a hit gets N(0, sigma) noise, is clamped to [0, max_range_m]
  // and rounded to resolution_m; a beam that hits nothing within max_range_m reads
  // max_range_m (as the nearest float not below it, so `range >= max_range_m` holds).
  // Advances the noise generator: not const, not thread-safe.
  LaserScan scan(const Pose2& T_world_vehicle, double stamp_s);

  const SimulatedLaserOptions& options() const { return options_; }
  const Pose2& T_vehicle_sensor() const { return T_vehicle_sensor_; }

 private:
  const SimWorld* world_;
  SimulatedLaserOptions options_;
  Pose2 T_vehicle_sensor_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_;
};

// The paper's set-up: four lasers on a car, one at each corner, each facing outward
// along the bisector of its corner (front-left +45 deg, rear-left +135 deg,
// rear-right -135 deg, front-right -45 deg), so four 180-degree fields cover all
// round. The vehicle frame is the car's centre, x forward, y left. Indexed by Corner.
// length_m and width_m must be finite and > 0 (checked).
enum class Corner { kFrontLeft = 0, kRearLeft = 1, kRearRight = 2, kFrontRight = 3 };
const char* ToString(Corner corner);  // "front_left", ... (usable in sensor ids)
std::array<Pose2, 4> CornerMounts(double length_m = 4.5, double width_m = 1.8);

}  // namespace tessera
