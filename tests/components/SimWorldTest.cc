#include "components/SimWorld.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "components/SimulatedLaser.h"
#include "components/VehiclePath.h"

namespace tessera {
namespace {

using Eigen::Vector2d;
constexpr double kEps = 1e-9;

Vector2d Dir(double angle_rad) { return {std::cos(angle_rad), std::sin(angle_rad)}; }

SimWorld Box(double x0, double y0, double x1, double y1) {
  SimWorld w;
  EXPECT_TRUE(w.addPolygon({{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}).ok());
  return w;
}

// --- polygons ------------------------------------------------------------------

TEST(SimWorld, RejectsBadPolygons) {
  SimWorld w;
  Status s = w.addPolygon({{0, 0}, {1, 0}});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument);
  EXPECT_NE(s.error().message.find("at least 3 vertices"), std::string::npos);
  EXPECT_FALSE(w.addPolygon({{0, 0}, {1, 0}, {std::nan(""), 1}}).ok());
  s = w.addPolygon({{0, 0}, {1, 0}, {1, 0}, {0, 1}});
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("shorter than 1 micrometre"), std::string::npos);
  EXPECT_FALSE(w.addRectangle({0, 0, 0}, 0.0, 1.0).ok());
  EXPECT_FALSE(w.addRegularPolygon({0, 0}, 1.0, 2).ok());
  EXPECT_EQ(w.edgeCount(), 0u);
  EXPECT_TRUE(w.polygons().empty());
}

TEST(SimWorld, BoundsCoverAllVertices) {
  SimWorld w = Box(0, 0, 10, 4);
  ASSERT_TRUE(w.addRectangle({20, 5, std::numbers::pi / 2}, 4.0, 2.0).ok());  // x in [19, 21], y in [3, 7]
  const WorldBounds b = w.bounds();
  EXPECT_NEAR(b.min_m.x(), 0.0, kEps);
  EXPECT_NEAR(b.min_m.y(), 0.0, kEps);
  EXPECT_NEAR(b.max_m.x(), 21.0, kEps);
  EXPECT_NEAR(b.max_m.y(), 7.0, kEps);
  EXPECT_EQ(w.edgeCount(), 8u);
}

// --- ray casting ---------------------------------------------------------------

TEST(SimWorldRay, AxisAlignedBoxFromInside) {
  const SimWorld w = Box(0, 0, 10, 4);
  const Vector2d o(2, 1);
  EXPECT_NEAR(*w.castRay(o, {1, 0}, 100), 8.0, kEps);
  EXPECT_NEAR(*w.castRay(o, {-1, 0}, 100), 2.0, kEps);
  EXPECT_NEAR(*w.castRay(o, {0, 1}, 100), 3.0, kEps);
  EXPECT_NEAR(*w.castRay(o, {0, -1}, 100), 1.0, kEps);
  // Diagonal: meets y = 4 at x = 5 after 3 sqrt 2.
  EXPECT_NEAR(*w.castRay(o, Dir(std::numbers::pi / 4), 100), 3.0 * std::numbers::sqrt2, kEps);
  // 30 degrees up: meets y = 4 after 3 / sin 30 = 6 (x = 2 + 6 cos 30 = 7.2 < 10).
  EXPECT_NEAR(*w.castRay(o, Dir(std::numbers::pi / 6), 100), 6.0, kEps);
}

TEST(SimWorldRay, FortyFiveDegreeWall) {
  // Triangle whose hypotenuse lies on x + y = 4.
  SimWorld w;
  ASSERT_TRUE(w.addPolygon({{4, 0}, {4, 4}, {0, 4}}).ok());
  EXPECT_NEAR(*w.castRay({0, 0}, Dir(std::numbers::pi / 4), 100), 2.0 * std::numbers::sqrt2, kEps);  // normal incidence
  EXPECT_NEAR(*w.castRay({0, 1}, {1, 0}, 100), 3.0, kEps);   // 45 degrees incidence, hits (3, 1)
  EXPECT_NEAR(*w.castRay({1, -2}, {0, 1}, 100), 5.0, kEps);  // from below, hits (1, 3)
}

TEST(SimWorldRay, HitsVertices) {
  const SimWorld box = Box(0, 0, 10, 10);
  // From inside straight into a corner, where two edges meet.
  EXPECT_NEAR(*box.castRay({5, 5}, Dir(std::numbers::pi / 4), 100), 5.0 * std::numbers::sqrt2, kEps);
  EXPECT_NEAR(*box.castRay({5, 5}, Dir(-3 * std::numbers::pi / 4), 100), 5.0 * std::numbers::sqrt2, kEps);
  // From outside, grazing the corner (0, 10) only: touching counts as a hit.
  EXPECT_NEAR(*box.castRay({-1, 9}, Dir(std::numbers::pi / 4), 100), std::numbers::sqrt2, kEps);
  // Through the corner (0, 10) into the box.
  EXPECT_NEAR(*box.castRay({-1, 11}, Dir(-std::numbers::pi / 4), 100), std::numbers::sqrt2, kEps);
  // Triangle tip (4, 0) met head-on along y = 0.
  SimWorld tri;
  ASSERT_TRUE(tri.addPolygon({{4, 0}, {4, 4}, {0, 4}}).ok());
  EXPECT_NEAR(*tri.castRay({1, 0}, {1, 0}, 100), 3.0, kEps);
  // A fine regular polygon, each ray aimed exactly at a vertex (whose two edges both
  // end there): no ray leaks out between them.
  SimWorld disc;
  ASSERT_TRUE(disc.addRegularPolygon({3, -2}, 5.0, 720).ok());
  for (int i = 0; i < 720; ++i) {
    const std::optional<double> d = disc.castRay({3, -2}, Dir(2.0 * std::numbers::pi * i / 720), 100);
    ASSERT_TRUE(d.has_value()) << "vertex " << i;
    EXPECT_NEAR(*d, 5.0, 1e-9) << "vertex " << i;
  }
}

TEST(SimWorldRay, MissesGiveNullopt) {
  const SimWorld w = Box(5, 5, 6, 6);
  EXPECT_FALSE(w.castRay({0, 0}, {-1, 0}, 100).has_value());                       // away from it
  EXPECT_FALSE(w.castRay({0, 0}, {1, 0}, 100).has_value());                        // passes below
  EXPECT_FALSE(w.castRay({0, 0}, Dir(std::numbers::pi / 4), 7.0).has_value());     // hit at 5 sqrt 2 > 7
  EXPECT_NEAR(*w.castRay({0, 5.5}, {1, 0}, 5.0), 5.0, kEps);                       // exactly at max range
  EXPECT_FALSE(w.castRay({0, 5.5}, {1, 0}, 5.0 - 1e-6).has_value());
  EXPECT_FALSE(w.castRay({0, 5.5}, {1, 0}, -1.0).has_value());
  EXPECT_FALSE(SimWorld().castRay({0, 0}, {1, 0}, 1e9).has_value());              // empty world
}

TEST(SimWorldRay, ParallelAndCollinearEdges) {
  const SimWorld w = Box(2, 0, 4, 1);
  // Parallel to the bottom and top edges, off their lines: only the far side edges count.
  EXPECT_NEAR(*w.castRay({0, 0.5}, {1, 0}, 100), 2.0, kEps);
  EXPECT_FALSE(w.castRay({0, -0.5}, {1, 0}, 100).has_value());
  EXPECT_FALSE(w.castRay({0, 1.0 + 1e-6}, {1, 0}, 100).has_value());
  // Along the bottom edge's own line: first contact at the corner (2, 0).
  EXPECT_NEAR(*w.castRay({0, 0}, {1, 0}, 100), 2.0, kEps);
  EXPECT_NEAR(*w.castRay({9, 1}, {-1, 0}, 100), 5.0, kEps);
  // Along the line but pointing away from the edge.
  EXPECT_FALSE(w.castRay({0, 0}, {-1, 0}, 100).has_value());
}

TEST(SimWorldRay, OriginOnAnEdgeGivesZero) {
  const SimWorld w = Box(2, 0, 4, 1);
  EXPECT_NEAR(*w.castRay({2, 0.5}, {1, 0}, 100), 0.0, kEps);   // into the box
  EXPECT_NEAR(*w.castRay({2, 0.5}, {-1, 0}, 100), 0.0, kEps);  // away from it
  EXPECT_NEAR(*w.castRay({3, 0}, {1, 0}, 100), 0.0, kEps);     // along the edge
  EXPECT_NEAR(*w.castRay({4, 1}, Dir(0.3), 100), 0.0, kEps);   // on a vertex
}

// --- point queries -------------------------------------------------------------

TEST(SimWorld, InsideAndDistance) {
  SimWorld w;
  // A C shape: the notch x in [1, 3], y in [1, 2] is outside.
  ASSERT_TRUE(w.addPolygon({{0, 0}, {3, 0}, {3, 1}, {1, 1}, {1, 2}, {3, 2}, {3, 3}, {0, 3}}).ok());
  EXPECT_TRUE(w.isInsideObstacle({0.5, 1.5}));
  EXPECT_TRUE(w.isInsideObstacle({2.0, 0.5}));
  EXPECT_TRUE(w.isInsideObstacle({2.0, 2.5}));
  EXPECT_FALSE(w.isInsideObstacle({2.0, 1.5}));
  EXPECT_FALSE(w.isInsideObstacle({-1.0, 1.5}));
  EXPECT_FALSE(w.isInsideObstacle({4.0, 0.0}));  // level with a vertex, beside the polygon
  EXPECT_NEAR(w.distanceToNearestWall({2.0, 1.5}), 0.5, kEps);
  EXPECT_NEAR(w.distanceToNearestWall({0.5, 1.5}), 0.5, kEps);
  EXPECT_NEAR(w.distanceToNearestWall({6.0, 7.0}), 5.0, kEps);  // nearest is the corner (3, 3)
  EXPECT_TRUE(std::isinf(SimWorld().distanceToNearestWall({0, 0})));
}

// --- the car park and its loop -------------------------------------------------

TEST(ParkingLot, ExtentAndContents) {
  const SimWorld w = SimWorld::ParkingLot();
  const WorldBounds b = w.bounds();
  EXPECT_NEAR(b.min_m.x(), -0.3, kEps);
  EXPECT_NEAR(b.min_m.y(), -0.3, kEps);
  EXPECT_NEAR(b.max_m.x(), 40.3, kEps);
  EXPECT_NEAR(b.max_m.y(), 30.3, kEps);
  EXPECT_GT(w.polygons().size(), 20u);
  // Some edge is neither horizontal nor vertical (chamfer, rotated car, pillars).
  bool slanted = false;
  for (const ObstaclePolygon& p : w.polygons())
    for (size_t i = 0; i < p.vertices_world_m.size(); ++i) {
      const Vector2d e = p.vertices_world_m[(i + 1) % p.vertices_world_m.size()] - p.vertices_world_m[i];
      if (std::abs(e.x()) > 0.1 && std::abs(e.y()) > 0.1) slanted = true;
    }
  EXPECT_TRUE(slanted);
  // Ground truth points: inside a wall, a central car, the rotated car; free aisle.
  EXPECT_TRUE(w.isInsideObstacle({-0.15, 15.0}));
  EXPECT_TRUE(w.isInsideObstacle({12.0, 12.0}));
  EXPECT_TRUE(w.isInsideObstacle({37.0, 3.5}));
  EXPECT_FALSE(w.isInsideObstacle({20.0, 7.5}));
  EXPECT_FALSE(w.isInsideObstacle({40.15, 15.0}));  // in the gate
  // The chamfer: from (30, 20) toward north-east, x + y = 64 is 14 / sqrt 2 away.
  EXPECT_NEAR(*w.castRay({30, 20}, Dir(std::numbers::pi / 4), 100), 14.0 / std::numbers::sqrt2, 1e-9);
  // The gate opens on nothing; beside it the east wall answers at 5 m.
  EXPECT_FALSE(w.castRay({35, 15}, {1, 0}, 81.91).has_value());
  EXPECT_NEAR(*w.castRay({35, 10}, {1, 0}, 81.91), 5.0, 1e-9);
}

TEST(ParkingLot, DefaultLoopStaysClearOfObstacles) {
  const SimWorld w = SimWorld::ParkingLot();
  const VehiclePath path = VehiclePath::DefaultLoop();
  // The car body (4.5 x 1.8) reaches sqrt(2.25^2 + 0.9^2) = 2.42 m from its centre,
  // so >= 2.5 m clearance at the centre keeps the whole body off every obstacle.
  const std::array<Pose2, 4> mounts = CornerMounts();
  double min_clearance = 1e9;
  for (double t = 0.0; t < path.period_s(); t += 0.02) {
    const Pose2 T_world_vehicle = path.at(t);
    ASSERT_FALSE(w.isInsideObstacle(T_world_vehicle.translation())) << "t = " << t;
    min_clearance = std::min(min_clearance, w.distanceToNearestWall(T_world_vehicle.translation()));
    for (const Pose2& T_vehicle_sensor : mounts) {
      const Vector2d p = (T_world_vehicle * T_vehicle_sensor).translation();
      ASSERT_FALSE(w.isInsideObstacle(p)) << "t = " << t;
      ASSERT_GT(w.distanceToNearestWall(p), 0.1) << "t = " << t;
    }
  }
  EXPECT_GE(min_clearance, 2.5);
}

TEST(VehiclePath, DefaultLoopGeometry) {
  const VehiclePath path = VehiclePath::DefaultLoop();
  const double length = 2.0 * (22.0 + 7.0) + 2.0 * std::numbers::pi * 4.0;
  EXPECT_NEAR(path.length_m(), length, 1e-12);
  EXPECT_NEAR(path.speed_mps(), 2.0, 1e-12);
  EXPECT_NEAR(path.period_s(), length / 2.0, 1e-12);
  const Pose2 start = path.at(0.0);
  EXPECT_NEAR(start.x_m, 9.0, 1e-12);
  EXPECT_NEAR(start.y_m, 7.5, 1e-12);
  EXPECT_NEAR(start.yaw_rad, 0.0, 1e-12);
  // Middle of the first arc: 45 degrees round the centre (31, 11.5), heading north-east.
  const Pose2 arc = path.at((22.0 + std::numbers::pi) / 2.0);
  EXPECT_NEAR(arc.x_m, 31.0 + 4.0 * std::cos(-std::numbers::pi / 4), 1e-9);
  EXPECT_NEAR(arc.y_m, 11.5 + 4.0 * std::sin(-std::numbers::pi / 4), 1e-9);
  EXPECT_NEAR(arc.yaw_rad, std::numbers::pi / 4, 1e-9);
  // Every sample lies within the loop's box.
  for (double t = 0.0; t < path.period_s(); t += 0.1) {
    const Pose2 p = path.at(t);
    EXPECT_GE(p.x_m, 5.0 - 1e-9);
    EXPECT_LE(p.x_m, 35.0 + 1e-9);
    EXPECT_GE(p.y_m, 7.5 - 1e-9);
    EXPECT_LE(p.y_m, 22.5 + 1e-9);
  }
}

TEST(VehiclePath, PeriodicSmoothAndTangent) {
  const VehiclePath path = VehiclePath::DefaultLoop();
  const double T = path.period_s();
  for (double t : {0.0, 3.3, 17.0, 40.0}) {
    for (double k : {-2.0, 1.0, 5.0}) {
      const Pose2 a = path.at(t), b = path.at(t + k * T);
      EXPECT_NEAR(a.x_m, b.x_m, 1e-9);
      EXPECT_NEAR(a.y_m, b.y_m, 1e-9);
      EXPECT_NEAR(Pose2::NormalizeAngle(a.yaw_rad - b.yaw_rad), 0.0, 1e-9);
    }
  }
  // Central differences: speed 2 m/s along the heading everywhere; the heading
  // changes at most speed / radius = 0.5 rad/s (no jumps at the pieces' joints).
  const double dt = 1e-4;
  for (double t = 0.0; t < T; t += 0.01) {
    const Pose2 m = path.at(t - dt), p = path.at(t + dt), c = path.at(t);
    const Vector2d v = (p.translation() - m.translation()) / (2 * dt);
    EXPECT_NEAR(v.norm(), 2.0, 1e-4) << "t = " << t;
    EXPECT_NEAR(v.normalized().dot(Dir(c.yaw_rad)), 1.0, 1e-6) << "t = " << t;
    EXPECT_LE(std::abs(Pose2::NormalizeAngle(p.yaw_rad - m.yaw_rad)) / (2 * dt), 0.5 + 1e-6) << "t = " << t;
  }
}

TEST(VehiclePath, OptionsValidation) {
  RoundedRectanglePathOptions o;
  EXPECT_TRUE(o.validate().ok());
  o.corner_radius_m = 0.0;
  Expected<VehiclePath> p = VehiclePath::RoundedRectangle(o);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.error().kind, ErrorKind::kInvalidArgument);
  EXPECT_NE(p.error().message.find("corner_radius_m"), std::string::npos);
  o = {};
  o.corner_radius_m = 8.0;  // the loop is only 15 m tall
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.speed_mps = -1.0;
  EXPECT_NE(o.validate().error().message.find("speed_mps"), std::string::npos);
  o = {};
  o.x_max_m = o.x_min_m;
  EXPECT_FALSE(o.validate().ok());
  // A circle (radius = half the side) is a valid loop.
  o = {0, 0, 10, 10, 5.0, 1.0};
  p = VehiclePath::RoundedRectangle(o);
  ASSERT_TRUE(p.ok());
  EXPECT_NEAR(p->length_m(), 10.0 * std::numbers::pi, 1e-12);
  EXPECT_NEAR((p->at(1.234).translation() - Vector2d(5, 5)).norm(), 5.0, 1e-9);
}

}  // namespace
}  // namespace tessera
