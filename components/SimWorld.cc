#include "components/SimWorld.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <utility>

#include "core/Check.h"

namespace tessera {
namespace {

// Contact tolerance (m): a ray passing within this of a vertex or starting this close
// to an edge touches it. Far below any sensor resolution, far above rounding error
// for coordinates of a few hundred metres.
constexpr double kTouch_m = 1e-9;
// Below this |sin| between ray and edge, the two are treated as parallel.
constexpr double kParallelSin = 1e-12;
constexpr double kMinEdge_m = 1e-6;

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

double DistanceToSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& e) {
  const double len2 = e.squaredNorm();
  const double s = std::clamp((p - a).dot(e) / len2, 0.0, 1.0);
  return (p - (a + s * e)).norm();
}

}  // namespace

Status SimWorld::addPolygon(std::vector<Eigen::Vector2d> vertices_world_m) {
  const size_t n = vertices_world_m.size();
  if (n < 3)
    return MakeError(ErrorKind::kInvalidArgument,
                     "SimWorld polygon needs at least 3 vertices, got " + std::to_string(n));
  for (const Eigen::Vector2d& v : vertices_world_m)
    if (!v.allFinite()) return MakeError(ErrorKind::kInvalidArgument, "SimWorld polygon has a non-finite vertex");
  for (size_t i = 0; i < n; ++i)
    if ((vertices_world_m[(i + 1) % n] - vertices_world_m[i]).norm() < kMinEdge_m)
      return MakeError(ErrorKind::kInvalidArgument,
                       "SimWorld polygon edge " + std::to_string(i) + " is shorter than 1 micrometre");

  WorldBounds box{vertices_world_m[0], vertices_world_m[0]};
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = vertices_world_m[i];
    edges_.push_back({a, vertices_world_m[(i + 1) % n] - a});
    box.min_m = box.min_m.cwiseMin(a);
    box.max_m = box.max_m.cwiseMax(a);
  }
  if (polygons_.empty()) {
    bounds_ = box;
  } else {
    bounds_.min_m = bounds_.min_m.cwiseMin(box.min_m);
    bounds_.max_m = bounds_.max_m.cwiseMax(box.max_m);
  }
  polygon_bounds_.push_back(box);
  polygons_.push_back({std::move(vertices_world_m)});
  return OkStatus();
}

Status SimWorld::addRectangle(const Pose2& T_world_rect, double length_m, double width_m) {
  if (!T_world_rect.isFinite()) return MakeError(ErrorKind::kInvalidArgument, "SimWorld rectangle pose must be finite");
  if (!std::isfinite(length_m) || !std::isfinite(width_m) || !(length_m > 0.0) || !(width_m > 0.0))
    return MakeError(ErrorKind::kInvalidArgument, "SimWorld rectangle length_m and width_m must be finite and > 0");
  const double hl = 0.5 * length_m, hw = 0.5 * width_m;
  return addPolygon({T_world_rect * Eigen::Vector2d(hl, hw), T_world_rect * Eigen::Vector2d(-hl, hw),
                     T_world_rect * Eigen::Vector2d(-hl, -hw), T_world_rect * Eigen::Vector2d(hl, -hw)});
}

Status SimWorld::addRegularPolygon(const Eigen::Vector2d& centre_world_m, double radius_m, int vertex_count) {
  if (!centre_world_m.allFinite() || !std::isfinite(radius_m) || !(radius_m > 0.0))
    return MakeError(ErrorKind::kInvalidArgument, "SimWorld regular polygon needs a finite centre and radius_m > 0");
  if (vertex_count < 3 || vertex_count > 4096)
    return MakeError(ErrorKind::kInvalidArgument,
                     "SimWorld regular polygon vertex_count must be in 3..4096, got " + std::to_string(vertex_count));
  std::vector<Eigen::Vector2d> v;
  v.reserve(static_cast<size_t>(vertex_count));
  for (int i = 0; i < vertex_count; ++i) {
    const double a = 2.0 * std::numbers::pi * i / vertex_count;
    v.push_back(centre_world_m + radius_m * Eigen::Vector2d(std::cos(a), std::sin(a)));
  }
  return addPolygon(std::move(v));
}

std::optional<double> SimWorld::castRay(const Eigen::Vector2d& origin_world_m, const Eigen::Vector2d& unit_dir,
                                        double max_range_m) const {
  TESSERA_CHECK(origin_world_m.allFinite() && unit_dir.allFinite());
  TESSERA_CHECK(std::abs(unit_dir.squaredNorm() - 1.0) < 1e-6);
  if (!(max_range_m >= 0.0)) return std::nullopt;  // also NaN

  const Eigen::Vector2d& o = origin_world_m;
  const Eigen::Vector2d& d = unit_dir;
  double best = std::numeric_limits<double>::infinity();
  for (const Edge& edge : edges_) {
    // Solve o + t d = a + s e for the ray parameter t (metres, d is unit) and the
    // edge parameter s in [0, 1].
    const Eigen::Vector2d ao = edge.a - o;
    const double edge_len = edge.e.norm();
    const double denom = Cross(d, edge.e);
    if (std::abs(denom) <= kParallelSin * edge_len) {
      // Parallel. Only an edge on the ray's own line can be hit; then the first
      // contact is its nearer end, or the origin if the origin lies on it.
      if (std::abs(Cross(ao, d)) > kTouch_m) continue;
      const double ta = ao.dot(d);
      const double tb = ta + edge.e.dot(d);
      if (std::max(ta, tb) < -kTouch_m) continue;
      best = std::min(best, std::max(0.0, std::min(ta, tb)));
      continue;
    }
    const double t = Cross(ao, edge.e) / denom;
    const double s = Cross(ao, d) / denom;
    // Tolerances in metres along each line, so that a ray through a shared vertex
    // hits at least one of its two edges, and one starting on an edge gives 0.
    const double s_tol = kTouch_m / edge_len;
    if (t < -kTouch_m || s < -s_tol || s > 1.0 + s_tol) continue;
    best = std::min(best, std::max(0.0, t));
  }
  if (best <= max_range_m) return best;
  return std::nullopt;
}

bool SimWorld::isInsideObstacle(const Eigen::Vector2d& p_world_m) const {
  for (size_t k = 0; k < polygons_.size(); ++k) {
    if (!polygon_bounds_[k].contains(p_world_m)) continue;
    // Even-odd crossing test along +x; the half-open rule on y counts each vertex once.
    const std::vector<Eigen::Vector2d>& v = polygons_[k].vertices_world_m;
    bool inside = false;
    for (size_t i = 0, j = v.size() - 1; i < v.size(); j = i++) {
      if ((v[i].y() > p_world_m.y()) != (v[j].y() > p_world_m.y())) {
        const double x_cross = v[j].x() + (p_world_m.y() - v[j].y()) * (v[i].x() - v[j].x()) / (v[i].y() - v[j].y());
        if (p_world_m.x() < x_cross) inside = !inside;
      }
    }
    if (inside) return true;
  }
  return false;
}

double SimWorld::distanceToNearestWall(const Eigen::Vector2d& p_world_m) const {
  double best = std::numeric_limits<double>::infinity();
  for (const Edge& edge : edges_) best = std::min(best, DistanceToSegment(p_world_m, edge.a, edge.e));
  return best;
}

SimWorld SimWorld::ParkingLot() {
  SimWorld w;
  // TESSERA_CHECK: the layout is fixed data; a failure is a bug here, not bad input.
  const auto add = [](Status s) { TESSERA_CHECK(s.ok()); };
  constexpr double kWall_m = 0.3;
  constexpr double kCarLength_m = 4.5;
  constexpr double kCarWidth_m = 1.8;

  // The building: one C-shaped polygon, inner face then outer face, open at the gate
  // (x = 40, y in [13, 17]). The 45-degree chamfer x + y = 64 cuts the north-east
  // corner; its outer face is offset by the wall thickness (x + y = 64 + 0.3 sqrt 2).
  const double chamfer_out = 64.0 + kWall_m * std::numbers::sqrt2;
  add(w.addPolygon({{40.0, 17.0},
                    {40.0, 24.0},
                    {34.0, 30.0},
                    {0.0, 30.0},
                    {0.0, 0.0},
                    {40.0, 0.0},
                    {40.0, 13.0},
                    {40.0 + kWall_m, 13.0},
                    {40.0 + kWall_m, -kWall_m},
                    {-kWall_m, -kWall_m},
                    {-kWall_m, 30.0 + kWall_m},
                    {chamfer_out - (30.0 + kWall_m), 30.0 + kWall_m},
                    {40.0 + kWall_m, chamfer_out - (40.0 + kWall_m)},
                    {40.0 + kWall_m, 17.0}}));

  // Cars parked nose to wall (long axis along y: yaw 0 with length and width swapped keeps
  // the edges exactly axis-aligned), 2.5 m bays with some left empty;
  // rows end 2.6 m from the aisle centre lines (y = 7.5 and 22.5).
  for (double x : {7.0, 9.5, 12.0, 17.0, 19.5, 22.0, 24.5, 29.5, 32.0})
    add(w.addRectangle({x, 4.9 - kCarLength_m / 2, 0.0}, kCarWidth_m, kCarLength_m));  // south row
  for (double x : {7.0, 9.5, 14.5, 19.5, 22.0, 24.5, 29.5, 32.0})
    add(w.addRectangle({x, 25.1 + kCarLength_m / 2, 0.0}, kCarWidth_m, kCarLength_m));  // north row
  // Central double row, back to back across a 0.8 m spine centred on y = 15.
  for (double x : {12.0, 14.5, 19.5, 22.0, 27.0})
    add(w.addRectangle({x, 14.6 - kCarLength_m / 2, 0.0}, kCarWidth_m, kCarLength_m));
  for (double x : {12.0, 17.0, 19.5, 24.5, 27.0})
    add(w.addRectangle({x, 15.4 + kCarLength_m / 2, 0.0}, kCarWidth_m, kCarLength_m));
  // Parallel-parked along the west wall.
  for (double y : {10.0, 20.0}) add(w.addRectangle({0.5 + kCarWidth_m / 2, y, 0.0}, kCarWidth_m, kCarLength_m));
  // Non-Manhattan geometry: a car at 60 degrees in the south-east corner.
  add(w.addRectangle({37.0, 3.5, std::numbers::pi / 3.0}, kCarLength_m, kCarWidth_m));
  // Eight-sided pillars: in the spine and in empty bays.
  constexpr double kPillarRadius_m = 0.3;
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(9.0, 15.0), Eigen::Vector2d(17.0, 15.0), Eigen::Vector2d(23.0, 15.0),
                                   Eigen::Vector2d(31.0, 15.0), Eigen::Vector2d(14.5, 2.5), Eigen::Vector2d(27.0, 2.5),
                                   Eigen::Vector2d(17.0, 27.5), Eigen::Vector2d(27.0, 27.5)})
    add(w.addRegularPolygon(c, kPillarRadius_m, 8));
  return w;
}

}  // namespace tessera
