#include "components/SimulatedLaser.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "components/SimWorld.h"
#include "components/VehiclePath.h"

namespace tessera {
namespace {

using Eigen::Vector2d;
constexpr double kPi = std::numbers::pi;

SimWorld BoxRoom(double x0, double y0, double x1, double y1) {
  SimWorld w;
  EXPECT_TRUE(w.addPolygon({{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}).ok());
  return w;
}

SimulatedLaserOptions Exact() {
  SimulatedLaserOptions o;
  o.sigma_m = 0.0;
  return o;
}

TEST(SimulatedLaserOptions, DefaultsAreTheSickLms291) {
  const SimulatedLaserOptions o;
  ASSERT_TRUE(o.validate().ok());
  const BeamGeometry g = o.geometry();
  EXPECT_EQ(g.beam_count, 361);
  EXPECT_NEAR(g.angleOf(0), -kPi / 2, 1e-12);
  EXPECT_NEAR(g.angleOf(180), 0.0, 1e-12);
  EXPECT_NEAR(g.angleOf(360), kPi / 2, 1e-12);
  EXPECT_NEAR(g.beam_aperture_rad, kPi / 360, 1e-15);
  EXPECT_EQ(o.sigma_m, 0.027);
  EXPECT_EQ(o.max_range_m, 81.91);
  EXPECT_EQ(o.min_range_m, 0.0);
  EXPECT_EQ(o.resolution_m, 0.01);
  EXPECT_EQ(o.seed, 1u);
}

TEST(SimulatedLaserOptions, ValidationNamesTheBadField) {
  struct Case {
    void (*mutate)(SimulatedLaserOptions&);
    const char* field;
  };
  const Case cases[] = {
      {[](SimulatedLaserOptions& o) { o.beam_count = 0; }, "beam_count"},
      {[](SimulatedLaserOptions& o) { o.beam_count = 70000; }, "beam_count"},
      {[](SimulatedLaserOptions& o) { o.first_angle_rad = std::nan(""); }, "first_angle_rad"},
      {[](SimulatedLaserOptions& o) { o.angle_increment_rad = 0.0; }, "angle_increment_rad"},
      {[](SimulatedLaserOptions& o) { o.angle_increment_rad = kPi / 90; }, "full turn"},  // 361 x 2 deg
      {[](SimulatedLaserOptions& o) { o.sigma_m = -0.01; }, "sigma_m"},
      {[](SimulatedLaserOptions& o) { o.sigma_m = std::numeric_limits<double>::infinity(); }, "sigma_m"},
      {[](SimulatedLaserOptions& o) { o.max_range_m = 0.0; }, "max_range_m"},
      {[](SimulatedLaserOptions& o) { o.min_range_m = -1.0; }, "min_range_m"},
      {[](SimulatedLaserOptions& o) { o.min_range_m = 81.91; }, "min_range_m"},
      {[](SimulatedLaserOptions& o) { o.resolution_m = -0.01; }, "resolution_m"},
      {[](SimulatedLaserOptions& o) { o.resolution_m = 100.0; }, "resolution_m"},
  };
  for (const Case& c : cases) {
    SimulatedLaserOptions o;
    c.mutate(o);
    const Status s = o.validate();
    ASSERT_FALSE(s.ok()) << c.field;
    EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument);
    EXPECT_NE(s.error().message.find(c.field), std::string::npos) << s.error().message;
    EXPECT_NE(s.error().message.find("SimulatedLaserOptions"), std::string::npos) << s.error().message;
  }
  SimulatedLaserOptions o;
  o.resolution_m = 0.0;  // no rounding
  EXPECT_TRUE(o.validate().ok());
  o.sigma_m = 0.0;
  EXPECT_TRUE(o.validate().ok());
}

TEST(SimulatedLaser, CreateReturnsErrors) {
  const SimWorld w = BoxRoom(0, 0, 10, 10);
  SimulatedLaserOptions o;
  o.beam_count = -3;
  Expected<SimulatedLaser> laser = SimulatedLaser::Create(w, o, {});
  ASSERT_FALSE(laser.ok());
  EXPECT_NE(laser.error().message.find("beam_count"), std::string::npos);
  EXPECT_FALSE(SimulatedLaser::Create(w, {}, {std::nan(""), 0, 0}).ok());
  EXPECT_TRUE(SimulatedLaser::Create(w, {}, {}).ok());
}

TEST(SimulatedLaser, ScanCarriesItsGeometryAndPoses) {
  const SimWorld w = BoxRoom(0, 0, 10, 10);
  SimulatedLaserOptions o;
  o.min_range_m = 0.2;
  const Pose2 T_vehicle_sensor{0.5, -0.2, 0.1};
  SimulatedLaser laser(w, o, T_vehicle_sensor);
  const Pose2 T_world_vehicle{5, 5, 0.3};
  const LaserScan s = laser.scan(T_world_vehicle, 12.5);
  EXPECT_EQ(s.stamp_s, 12.5);
  EXPECT_EQ(s.geometry.beam_count, 361);
  EXPECT_EQ(s.geometry.first_angle_rad, o.first_angle_rad);
  EXPECT_EQ(s.geometry.angle_increment_rad, o.angle_increment_rad);
  EXPECT_EQ(s.geometry.beam_aperture_rad, o.angle_increment_rad);
  EXPECT_EQ(s.ranges_m.size(), 361u);
  EXPECT_EQ(s.min_range_m, 0.2);
  EXPECT_EQ(s.max_range_m, 81.91);
  EXPECT_EQ(s.T_world_vehicle.x_m, 5.0);
  EXPECT_EQ(s.T_world_vehicle.yaw_rad, 0.3);
  EXPECT_EQ(s.T_vehicle_sensor.x_m, 0.5);
  EXPECT_EQ(s.T_vehicle_sensor.yaw_rad, 0.1);
}

TEST(SimulatedLaser, BeamAnglesComposeVehicleAndMount) {
  const SimWorld w = BoxRoom(0, 0, 10, 4);
  // Sensor turned left by 90 degrees on a vehicle at (2, 1) heading +x.
  SimulatedLaser up(w, Exact(), {0, 0, kPi / 2});
  LaserScan s = up.scan({2, 1, 0}, 0);
  EXPECT_FLOAT_EQ(s.ranges_m[180], 3.0f);  // centre beam: +y
  EXPECT_FLOAT_EQ(s.ranges_m[0], 8.0f);    // -90 deg in the sensor: world +x
  EXPECT_FLOAT_EQ(s.ranges_m[360], 2.0f);  // +90 deg: world -x
  // Mount 1 m ahead of a vehicle at (1, 1) heading +y: the sensor is at (1, 2) facing +y.
  SimulatedLaser ahead(w, Exact(), {1, 0, 0});
  s = ahead.scan({1, 1, kPi / 2}, 0);
  EXPECT_FLOAT_EQ(s.ranges_m[180], 2.0f);
  EXPECT_FLOAT_EQ(s.ranges_m[0], 9.0f);  // to the right of +y is +x
}

TEST(SimulatedLaser, SigmaZeroIsExactRayCastingRoundedToOneCentimetre) {
  const SimWorld w = SimWorld::ParkingLot();
  const VehiclePath path = VehiclePath::DefaultLoop();
  const std::array<Pose2, 4> mounts = CornerMounts();
  const float no_return = static_cast<float>(81.91);
  int hits = 0, misses = 0;
  for (const Pose2& T_vehicle_sensor : mounts) {
    SimulatedLaser laser(w, Exact(), T_vehicle_sensor);
    for (double t = 0.0; t < path.period_s(); t += 2.0) {
      const Pose2 T_world_vehicle = path.at(t);
      const LaserScan s = laser.scan(T_world_vehicle, t);
      const Pose2 T_world_sensor = T_world_vehicle * T_vehicle_sensor;
      for (int b = 0; b < 361; ++b) {
        const double a = T_world_sensor.yaw_rad + s.geometry.angleOf(b);
        const std::optional<double> d =
            w.castRay(T_world_sensor.translation(), {std::cos(a), std::sin(a)}, 81.91);
        const float r = s.ranges_m[static_cast<size_t>(b)];
        if (!d) {
          ++misses;
          ASSERT_EQ(r, no_return);
          continue;
        }
        ++hits;
        ASSERT_NEAR(r, std::round(*d * 100.0) / 100.0, 1e-5) << "t " << t << " beam " << b;
        ASSERT_NEAR(r * 100.0, std::round(r * 100.0), 1e-3);  // a whole number of centimetres
      }
    }
  }
  EXPECT_GT(hits, 10000);
  EXPECT_GT(misses, 0);  // the gate
}

TEST(SimulatedLaser, NoiseStatistics) {
  // All true ranges are 20..28.3 m, far from 0 and the maximum, so no clamping.
  const SimWorld w = BoxRoom(-20, -20, 20, 20);
  SimulatedLaser laser(w, SimulatedLaserOptions{}, {});
  const Pose2 T_world_vehicle{0, 0, 0.123};
  std::vector<double> exact(361);
  for (int b = 0; b < 361; ++b) {
    const double a = T_world_vehicle.yaw_rad + laser.options().geometry().angleOf(b);
    exact[static_cast<size_t>(b)] = *w.castRay({0, 0}, {std::cos(a), std::sin(a)}, 81.91);
  }
  const int scans = 200;
  double sum = 0, sum2 = 0, max_abs = 0;
  for (int k = 0; k < scans; ++k) {
    const LaserScan s = laser.scan(T_world_vehicle, k * 0.1);
    for (size_t b = 0; b < 361; ++b) {
      const double e = s.ranges_m[b] - exact[b];
      sum += e;
      sum2 += e * e;
      max_abs = std::max(max_abs, std::abs(e));
    }
  }
  const double n = scans * 361.0;  // 72,200 readings
  const double mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  // Error = Gaussian noise + rounding to 1 cm (about uniform on +-5 mm and independent
  // of the noise since sigma >> 1 cm), so sd -> sqrt(0.027^2 + 0.01^2 / 12) = 0.02715.
  // Standard error of the mean: 0.027 / sqrt(72200) = 1.0e-4 -> tolerance 5e-4 (5 s.e.).
  // Standard error of the sd: 0.027 / sqrt(2 * 72200) = 7.1e-5 -> tolerance 4e-4
  // (over 5 s.e.; it also admits the nominal 0.027 without the rounding term).
  EXPECT_NEAR(mean, 0.0, 5e-4);
  EXPECT_NEAR(sd, std::sqrt(0.027 * 0.027 + 0.01 * 0.01 / 12.0), 4e-4);
  // P(|N| > 6 sigma) ~ 2e-9 per reading: none expected in 72,200.
  EXPECT_LT(max_abs, 6 * 0.027 + 0.005);
}

TEST(SimulatedLaser, SameSeedSameScans) {
  const SimWorld w = SimWorld::ParkingLot();
  const Pose2 mount = CornerMounts()[0];
  const VehiclePath path = VehiclePath::DefaultLoop();
  SimulatedLaser a(w, {}, mount), b(w, {}, mount);
  SimulatedLaserOptions other;
  other.seed = 2;
  SimulatedLaser c(w, other, mount);
  std::vector<float> previous;
  for (double t : {0.0, 0.1, 0.2}) {
    const LaserScan sa = a.scan(path.at(t), t), sb = b.scan(path.at(t), t), sc = c.scan(path.at(t), t);
    EXPECT_EQ(sa.ranges_m, sb.ranges_m);
    EXPECT_NE(sa.ranges_m, sc.ranges_m);
    EXPECT_NE(sa.ranges_m, previous);  // the noise advances from scan to scan
    previous = sa.ranges_m;
  }
  // A second identical scan from the same pose still differs (new noise).
  SimulatedLaser d(w, {}, mount);
  EXPECT_NE(d.scan(path.at(0), 0).ranges_m, d.scan(path.at(0), 0).ranges_m);
}

TEST(SimulatedLaser, BeamsThroughTheGateReportNoReturn) {
  const SimWorld w = SimWorld::ParkingLot();
  SimulatedLaser laser(w, {}, {});
  // Vehicle on the east aisle, level with the gate (y in [13, 17] at x = 40), facing it.
  const LaserScan s = laser.scan({35, 15, 0}, 0);
  // The gate subtends atan(2 / 5.3) = 20.7 deg at its outer face: beams within
  // +-20 deg (indices 140..220) all leave the car park.
  for (int b = 140; b <= 220; ++b) {
    EXPECT_EQ(s.ranges_m[static_cast<size_t>(b)], static_cast<float>(81.91)) << b;
    EXPECT_GE(static_cast<double>(s.ranges_m[static_cast<size_t>(b)]), s.max_range_m) << b;
  }
  // Just outside it the wall answers (beam 120: -30 deg, hits x = 40 at 5 / cos 30).
  EXPECT_NEAR(s.ranges_m[120], 5.0 / std::cos(kPi / 6), 0.2);
}

TEST(SimulatedLaser, NoReturnReadsAtLeastTheMaximum) {
  // float(0.7) < 0.7: the reading must be rounded up, else it would look like a hit.
  ASSERT_LT(static_cast<double>(static_cast<float>(0.7)), 0.7);
  const SimWorld empty;
  for (double max_range : {0.7, 81.91, 12.345}) {
    SimulatedLaserOptions o;
    o.max_range_m = max_range;
    SimulatedLaser laser(empty, o, {});
    const LaserScan s = laser.scan({}, 0);
    for (float r : s.ranges_m) {
      EXPECT_GE(static_cast<double>(r), max_range);
      EXPECT_LT(static_cast<double>(r), max_range + 1e-5);
    }
  }
  // Hits beyond a short maximum are no-returns too: from (20, 7.5) most walls are > 10 m.
  SimulatedLaserOptions o = Exact();
  o.max_range_m = 10.0;
  const SimWorld lot = SimWorld::ParkingLot();
  SimulatedLaser laser(lot, o, {});
  const LaserScan s = laser.scan({20, 7.5, kPi / 2}, 0);
  int at_max = 0;
  for (float r : s.ranges_m) {
    EXPECT_LE(r, 10.0f);
    at_max += r == 10.0f;
  }
  EXPECT_GT(at_max, 0);
}

TEST(CornerMounts, CornersAndOutwardYaws) {
  const std::array<Pose2, 4> m = CornerMounts();
  const auto expect = [](const Pose2& p, double x, double y, double yaw) {
    EXPECT_NEAR(p.x_m, x, 1e-12);
    EXPECT_NEAR(p.y_m, y, 1e-12);
    EXPECT_NEAR(p.yaw_rad, yaw, 1e-12);
  };
  expect(m[static_cast<size_t>(Corner::kFrontLeft)], 2.25, 0.9, kPi / 4);
  expect(m[static_cast<size_t>(Corner::kRearLeft)], -2.25, 0.9, 3 * kPi / 4);
  expect(m[static_cast<size_t>(Corner::kRearRight)], -2.25, -0.9, -3 * kPi / 4);
  expect(m[static_cast<size_t>(Corner::kFrontRight)], 2.25, -0.9, -kPi / 4);
  const std::array<Pose2, 4> big = CornerMounts(10.0, 4.0);
  expect(big[0], 5.0, 2.0, kPi / 4);
  expect(big[2], -5.0, -2.0, -3 * kPi / 4);
  EXPECT_STREQ(ToString(Corner::kFrontLeft), "front_left");
  EXPECT_STREQ(ToString(Corner::kRearRight), "rear_right");
}

TEST(CornerMounts, TogetherTheySeeAllRound) {
  const std::array<Pose2, 4> m = CornerMounts();
  // Each sensor sees the half plane x >= 0 of its own frame (its 180 deg field). Every
  // point on a 5 m circle round the car is seen by at least one, by two where fields overlap.
  for (int i = 0; i < 3600; ++i) {
    const double a = 2.0 * kPi * i / 3600;
    const Vector2d p_vehicle = 5.0 * Vector2d(std::cos(a), std::sin(a));
    int seen = 0;
    for (const Pose2& T_vehicle_sensor : m) seen += (T_vehicle_sensor.inverse() * p_vehicle).x() >= 0.0;
    EXPECT_GE(seen, 1) << "direction " << a;
  }
  // Each sensor faces away from the car's centre.
  for (const Pose2& T_vehicle_sensor : m) {
    const Vector2d centre_sensor = T_vehicle_sensor.inverse() * Vector2d(0, 0);
    EXPECT_LT(centre_sensor.x(), 0.0);
  }
}

}  // namespace
}  // namespace tessera
