#pragma once
// A static 2D world of solid obstacles, each a simple closed polygon, for the
// simulated sensors and for tests that need ground truth (which cells are
// occupied, how far is the nearest wall). Pure geometry: Eigen + standard library.
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "core/Expected.h"
#include "core/Pose2.h"

namespace tessera {

// Axis-aligned box in the world frame.
struct WorldBounds {
  Eigen::Vector2d min_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d max_m = Eigen::Vector2d::Zero();

  Eigen::Vector2d size_m() const { return max_m - min_m; }
  bool contains(const Eigen::Vector2d& p_world) const {
    return (p_world.array() >= min_m.array()).all() && (p_world.array() <= max_m.array()).all();
  }
};

// A closed polygon: vertex i is joined to vertex i+1 and the last to the first.
// Its interior (even-odd rule) is solid.
struct ObstaclePolygon {
  std::vector<Eigen::Vector2d> vertices_world_m;
};

class SimWorld {
 public:
  SimWorld() = default;

  // Adds a solid polygon. Errors: fewer than 3 vertices, a non-finite coordinate,
  // two consecutive vertices closer than 1 micrometre (a zero-length edge).
  Status addPolygon(std::vector<Eigen::Vector2d> vertices_world_m);
  // A length_m x width_m rectangle centred at T_world_rect, length along its x axis.
  Status addRectangle(const Pose2& T_world_rect, double length_m, double width_m);
  // A regular polygon approximating a disc (round pillars); the vertices lie on the circle.
  Status addRegularPolygon(const Eigen::Vector2d& centre_world_m, double radius_m, int vertex_count);

  // Distance along the ray to the first obstacle edge it meets, if that is at most
  // max_range_m. unit_dir must have unit norm (checked). Touching counts as hitting:
  // a ray through a vertex, grazing a corner or running along an edge hits at the
  // first contact; a ray whose origin lies on an edge (within 1 nm) returns 0 whatever
  // its direction. Parallel edges off the ray's line are never hit.
  std::optional<double> castRay(const Eigen::Vector2d& origin_world_m, const Eigen::Vector2d& unit_dir,
                                double max_range_m) const;

  // Whether the point is strictly inside some obstacle (points on an edge may go either way).
  bool isInsideObstacle(const Eigen::Vector2d& p_world_m) const;
  // Euclidean distance to the nearest obstacle edge (inside or outside); +inf if the world is empty.
  double distanceToNearestWall(const Eigen::Vector2d& p_world_m) const;

  // Bounding box of all vertices (zero box if empty).
  WorldBounds bounds() const { return bounds_; }
  const std::vector<ObstaclePolygon>& polygons() const { return polygons_; }
  size_t edgeCount() const { return edges_.size(); }

  // A car park, interior x in [0, 40] m, y in [0, 30] m, enclosed by 0.3 m thick
  // building walls (bounds [-0.3, 40.3] x [-0.3, 30.3]). A 4 m gate in the east wall
  // (x = 40, y in [13, 17]) opens on nothing, so beams through it see no return.
  // The north-east corner is cut by a 45-degree wall from (34, 30) to (40, 24).
  // Parked cars (4.5 x 1.8 m) stand in a south row, a north row, a central double
  // row and along the west wall; one car in the south-east corner is parked at 60
  // degrees; eight-sided pillars (radius 0.3 m) stand in the central spine.
  // VehiclePath::DefaultLoop() drives round the central rows with >= 2.5 m clearance.
  static SimWorld ParkingLot();

 private:
  struct Edge {
    Eigen::Vector2d a;  // start
    Eigen::Vector2d e;  // b - a
  };
  std::vector<ObstaclePolygon> polygons_;
  std::vector<WorldBounds> polygon_bounds_;  // one per polygon, to skip the inside test quickly
  std::vector<Edge> edges_;
  WorldBounds bounds_;
};

}  // namespace tessera
