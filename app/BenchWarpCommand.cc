// `tessera bench warp`: paper 000's Table I on real scans. Every requested backend
// and two outside comparators (OpenCV cv::remap, OctoMap insertPointCloud) warp the
// same scans in one process; errors are |Δ log-odds| per cell against the exact map
// overlay, times are warp plus fusion per scan. See docs/warp.md.
//
// Definitions:
//   - Grid: --grid-m W x H metres at --cell-m, world-aligned, placed for each scan so
//     that the sensor is at its centre (to the cell).
//   - Error cells: per scan, every cell that any method (exact included) gave a
//     non-zero value; mean and max over all scans' such cells. Errors compare one
//     scan's update (not the fused grid).
//   - Time per scan: the method's warp into the grid plus fusion. For Tessera's
//     backends that is the fusion service's own path (GridFuser): warpSparse() with
//     the grid as the clip (the backend writes only the cells it may touch, as row
//     runs) and WorldGrid::addRuns into one persistent world-aligned sparse grid
//     with clamping to ±7 (GridFuserOptions' default), so a larger grid costs more
//     only where a scan informs more cells. For opencv-remap (which writes every
//     cell of its destination) the add is into a persistent dense float grid of the
//     grid's size. For exact the time is a weight-cache miss (every scan has a new
//     pose), the cost a moving sensor pays.
//   - median_cpu_ms (beside median_ms and p90_ms): the process CPU time of the same
//     section, all threads (the cpu backend's pool, llvmpipe's threads): what the
//     work costs whatever else the machine runs.
//   - opencv-remap: the polar model as a CV_32F image (rows = radial cells up to the
//     scan's informative range, cols = beams), cv::remap with INTER_LINEAR and
//     BORDER_CONSTANT 0 through CV_32FC1 maps computed once per sensor geometry and
//     pose relative to the grid (building the image is timed, building the maps is
//     not: it is printed separately), plus the add.
//   - octomap: OcTree at --cell-m, hit points of the scan (no-return beams skipped,
//     rays not clipped to the grid) at z = cell/2, origin at z = cell/2,
//     prob_hit/prob_miss from the scan's median Dirac values at and before the hit,
//     clamping thresholds at 0 and 1 (log-odds ±inf, so it never clamps). Timed:
//     insertPointCloud into one persistent tree (OctoMap's own fusion). Error: a
//     fresh tree per scan, read back at the voxel layer z in [0, cell).
#include <octomap/octomap.h>
#include <sched.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "app/Commands.h"
#include "components/CarmenLogReader.h"
#include "components/DiracModel.h"
#include "fusion/WarpBackendFactory.h"

namespace tessera {

namespace {

struct BenchWarpCliOptions {
  std::string log;
  std::string backends;
  int scans = 20;
  std::string grid_m = "60x30";
  double cell_m = 0.05;
  std::string json;
};

constexpr float kClampLogOdds = 7.0f;

std::string Trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  const auto e = s.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

std::string MachineDescription() {
  std::ifstream in("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) model = Trim(line.substr(colon + 1));
      break;
    }
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  const int n = sched_getaffinity(0, sizeof set, &set) == 0 ? CPU_COUNT(&set) : static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN));
  return model + ", nproc " + std::to_string(n);
}

std::string CommitDescription() {
  FILE* p = popen("git rev-parse --short HEAD 2>/dev/null", "r");
  if (p == nullptr) return "unknown";
  char buf[128] = {0};
  const bool got = std::fgets(buf, sizeof buf, p) != nullptr;
  const int rc = pclose(p);
  const std::string s = got ? Trim(buf) : std::string();
  return rc == 0 && !s.empty() ? s : "unknown";
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t k = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::clamp<size_t>(k, 1, v.size()) - 1];
}

// CLI11 prints ValidationErrors but not RuntimeErrors: say why, then exit 2.
[[noreturn]] void Fail(const std::string& message) {
  std::fprintf(stderr, "%s\n", message.c_str());
  throw CLI::RuntimeError(2);
}

double MsSince(int64_t t0_ns) { return static_cast<double>(MonotonicNs() - t0_ns) * 1e-6; }

// CPU time of the whole process (all threads), ns: on a machine shared with other
// work, wall times grow with the load while this measures the work itself.
int64_t ProcessCpuNs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
}
double CpuMsSince(int64_t t0_ns) { return static_cast<double>(ProcessCpuNs() - t0_ns) * 1e-6; }

// The persistent grid every method fuses into.
void FuseClamped(const std::vector<float>& update, std::vector<float>& grid) {
  for (size_t k = 0; k < grid.size(); ++k) grid[k] = std::clamp(grid[k] + update[k], -kClampLogOdds, kClampLogOdds);
}

// One method's results over all scans.
struct MethodResult {
  std::string name;
  std::vector<double> times_ms;
  std::vector<double> cpu_ms;  // process CPU time of the same section (all threads)
  double err_sum = 0.0;
  double err_max = 0.0;
  int64_t err_cells = 0;
  double far_err_sum = 0.0;  // cells at least 3 m from the sensor (stdout only)
  int64_t far_err_cells = 0;
  GridPatch patch;            // this scan's update (dense, for the errors)
  SparsePatch sparse;         // the same as a backend wrote it (Tessera's backends)
  std::vector<float> fused;   // the persistent grid (opencv-remap)
  std::unique_ptr<WorldGrid> world;  // the persistent grid (Tessera's backends)
};

// cv::remap of the polar image, maps cached per geometry and pose relative to the grid.
class RemapComparator {
 public:
  // Returns the milliseconds spent building maps (0 when they were cached).
  double prepare(const PolarModel& model, const Pose2& T_world_sensor, const GridPatch& patch) {
    const BeamGeometry& g = model.beams();
    const RadialGeometry& r = model.radial();
    const double ox = T_world_sensor.x_m - static_cast<double>(patch.region.min_x) * patch.cell_m;
    const double oy = T_world_sensor.y_m - static_cast<double>(patch.region.min_y) * patch.cell_m;
    const std::vector<double> key = {g.first_angle_rad, g.angle_increment_rad, static_cast<double>(g.beam_count),
                                     r.first_range_m, r.cell_m, static_cast<double>(r.cell_count), ox, oy,
                                     T_world_sensor.yaw_rad, patch.cell_m, static_cast<double>(patch.width()),
                                     static_cast<double>(patch.height())};
    if (key == key_) return 0.0;
    const int64_t t0 = MonotonicNs();
    key_ = key;
    const int w = static_cast<int>(patch.width()), h = static_cast<int>(patch.height());
    map_x_.create(h, w, CV_32FC1);
    map_y_.create(h, w, CV_32FC1);
    // Angles relative to the middle of the field of view, so atan2 does not wrap inside it.
    const double mid = 0.5 * (g.first_angle_rad + g.angleOf(g.beam_count - 1));
    const double yaw = T_world_sensor.yaw_rad + mid;
    const double cy = std::cos(yaw), sy = std::sin(yaw);
    const double inc = g.beam_count > 1 ? g.angle_increment_rad : 1.0;
    for (int gy = 0; gy < h; ++gy) {
      float* mx = map_x_.ptr<float>(gy);
      float* my = map_y_.ptr<float>(gy);
      for (int gx = 0; gx < w; ++gx) {
        const double ex = (gx + 0.5) * patch.cell_m - ox, ey = (gy + 0.5) * patch.cell_m - oy;
        const double fx = cy * ex + sy * ey, fy = -sy * ex + cy * ey;  // in the FOV-centred frame
        const double theta = mid + std::atan2(fy, fx);
        // Column b's centre is pixel x = b; row i's centre is the radial cell's middle.
        mx[gx] = static_cast<float>((theta - g.first_angle_rad) / inc);
        my[gx] = static_cast<float>((std::hypot(fx, fy) - r.first_range_m) / r.cell_m - 0.5);
      }
    }
    return MsSince(t0);
  }

  // Timed part: the polar image and the remap.
  void warp(const PolarModel& model, GridPatch& out) {
    const int beams = model.beams().beam_count;
    int rows = 1;
    for (int b = 0; b < beams; ++b) rows = std::max(rows, model.extent(b));
    image_.create(rows, beams, CV_32FC1);
    for (int i = 0; i < rows; ++i) {
      float* row = image_.ptr<float>(i);
      for (int b = 0; b < beams; ++b) row[b] = model.at(b, i);
    }
    cv::Mat dst(static_cast<int>(out.height()), static_cast<int>(out.width()), CV_32FC1, out.values.data());
    cv::remap(image_, dst, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  }

 private:
  std::vector<double> key_;
  cv::Mat map_x_, map_y_, image_;
};

struct OctomapScan {
  octomap::Pointcloud points;
  octomap::point3d origin;
  double prob_hit = 0.7, prob_miss = 0.4;
};

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

OctomapScan MakeOctomapScan(const LaserScan& scan, const PolarModel& model, const Pose2& T, double cell_m) {
  OctomapScan o;
  const float z = static_cast<float>(0.5 * cell_m);
  o.origin = octomap::point3d(static_cast<float>(T.x_m), static_cast<float>(T.y_m), z);
  std::vector<double> occ, emp;
  for (int b = 0; b < scan.geometry.beam_count; ++b) {
    const double r = scan.ranges_m[static_cast<size_t>(b)];
    if (!std::isfinite(r) || r < scan.min_range_m || r >= scan.max_range_m) continue;  // no return or invalid
    const Eigen::Vector2d p = T * Eigen::Vector2d(r * std::cos(scan.geometry.angleOf(b)), r * std::sin(scan.geometry.angleOf(b)));
    o.points.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), z);
    const int e = model.extent(b);
    if (e >= 1) occ.push_back(model.at(b, e - 1));
    if (e >= 2) emp.push_back(model.at(b, 0));
  }
  // OctoMap has one hit and one miss value per tree: the scan's median Dirac values.
  if (!occ.empty()) o.prob_hit = 1.0 / (1.0 + std::exp(-Median(occ)));
  if (!emp.empty()) o.prob_miss = 1.0 / (1.0 + std::exp(-Median(emp)));
  return o;
}

void ConfigureTree(octomap::OcTree& tree, const OctomapScan& s) {
  tree.setProbHit(s.prob_hit);
  tree.setProbMiss(s.prob_miss);
  // logodds(0) = -inf, logodds(1) = +inf: the widest the API allows, so nothing clamps.
  tree.setClampingThresMin(0.0);
  tree.setClampingThresMax(1.0);
}

// Log-odds of the voxel layer z in [0, cell) over the patch; 0 where unknown.
void ReadBack(const octomap::OcTree& tree, GridPatch& out) {
  std::fill(out.values.begin(), out.values.end(), 0.0f);
  const double c = out.cell_m, zc = 0.5 * c;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const double half = 0.5 * it.getSize();
    const octomap::point3d p = it.getCoordinate();
    if (zc < p.z() - half || zc >= p.z() + half) continue;
    const int64_t x0 = std::max<int64_t>(out.region.min_x, static_cast<int64_t>(std::floor((p.x() - half) / c + 0.5)));
    const int64_t x1 = std::min<int64_t>(out.region.max_x, static_cast<int64_t>(std::floor((p.x() + half) / c + 0.5)));
    const int64_t y0 = std::max<int64_t>(out.region.min_y, static_cast<int64_t>(std::floor((p.y() - half) / c + 0.5)));
    const int64_t y1 = std::min<int64_t>(out.region.max_y, static_cast<int64_t>(std::floor((p.y() + half) / c + 0.5)));
    for (int64_t iy = y0; iy < y1; ++iy)
      for (int64_t ix = x0; ix < x1; ++ix)
        out.values[static_cast<size_t>((iy - out.region.min_y) * out.width() + (ix - out.region.min_x))] =
            it->getLogOdds();
  }
}

std::vector<std::string> SplitCommas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item = Trim(item);
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

void RunBenchWarp(const BenchWarpCliOptions& o) {
  // --- Options -----------------------------------------------------------------------
  if (o.scans < 1) throw CLI::ValidationError("--scans", "must be >= 1");
  if (!(o.cell_m >= 0.005 && o.cell_m <= 10.0)) throw CLI::ValidationError("--cell-m", "must be in [0.005, 10] m");
  double grid_w_m = 0.0, grid_h_m = 0.0;
  {
    const auto x = o.grid_m.find('x');
    char* end = nullptr;
    if (x == std::string::npos) throw CLI::ValidationError("--grid-m", "expected WxH in metres, e.g. 60x30");
    const std::string ws = o.grid_m.substr(0, x), hs = o.grid_m.substr(x + 1);
    grid_w_m = std::strtod(ws.c_str(), &end);
    const bool w_ok = !ws.empty() && end == ws.c_str() + ws.size();
    grid_h_m = std::strtod(hs.c_str(), &end);
    const bool h_ok = !hs.empty() && end == hs.c_str() + hs.size();
    if (!w_ok || !h_ok || !(grid_w_m > 0.0 && grid_h_m > 0.0))
      throw CLI::ValidationError("--grid-m", "'" + o.grid_m + "' is not WxH in metres, e.g. 60x30");
  }
  const int64_t gw = std::llround(grid_w_m / o.cell_m), gh = std::llround(grid_h_m / o.cell_m);
  if (gw < 1 || gh < 1 || static_cast<double>(gw) * static_cast<double>(gh) > 64e6)
    throw CLI::ValidationError("--grid-m", "the grid must have between 1 and 64 million cells");

  std::vector<WarpBackendKind> kinds;
  const std::vector<std::string> names = SplitCommas(o.backends);
  if (names.empty()) throw CLI::ValidationError("--backend", "name at least one backend, or 'all'");
  const bool all = names.size() == 1 && names[0] == "all";
  if (all) {
    kinds = AllWarpBackendKinds();
  } else {
    for (const std::string& n : names) {
      auto k = ParseWarpBackendKind(n);
      if (!k) throw CLI::ValidationError("--backend", k.error().message);
      if (std::find(kinds.begin(), kinds.end(), *k) == kinds.end()) kinds.push_back(*k);
    }
  }

  // --- Backends: exact first, as the reference ---------------------------------------
  std::vector<std::unique_ptr<WarpBackend>> backends;
  std::vector<MethodResult> results;
  bool exact_listed = false;
  {
    auto exact = MakeWarpBackend(WarpBackendKind::kExact);
    if (!exact) Fail("tessera bench warp: " + exact.error().ToString());
    backends.push_back(std::move(*exact));
    results.emplace_back().name = "exact";
  }
  for (WarpBackendKind k : kinds) {
    if (k == WarpBackendKind::kExact) {
      exact_listed = true;
      continue;
    }
    auto b = MakeWarpBackend(k);
    if (!b) {
      if (all) {
        std::fprintf(stderr, "tessera bench warp: skipping '%s': %s\n", std::string(ToString(k)).c_str(),
                     b.error().ToString().c_str());
        continue;
      }
      Fail("tessera bench warp: backend '" + std::string(ToString(k)) + "': " + b.error().ToString());
    }
    backends.push_back(std::move(*b));
    results.emplace_back().name = std::string(ToString(k));
  }
  const size_t n_backends = results.size();
  results.emplace_back().name = "opencv-remap";
  results.emplace_back().name = "octomap";
  MethodResult& remap_result = results[n_backends];
  MethodResult& octo_result = results[n_backends + 1];
  remap_result.fused.assign(static_cast<size_t>(gw * gh), 0.0f);
  for (size_t m = 0; m < n_backends; ++m) results[m].world = std::make_unique<WorldGrid>(o.cell_m);

  auto reader = CarmenLogReader::Open(o.log);
  if (!reader) throw CLI::ValidationError("--log", reader.error().ToString());

  RemapComparator remap;
  octomap::OcTree persistent_tree(o.cell_m);
  std::vector<double> remap_map_ms, exact_warm_ms;
  std::vector<uint8_t> touched(static_cast<size_t>(gw * gh));
  int done = 0;
  while (done < o.scans) {
    std::optional<CarmenScan> cs = reader->nextScan();
    if (!cs) break;
    const LaserScan& scan = cs->scan;
    auto model = BuildDiracModel(scan, DiracModelOptions{});
    if (!model) {
      std::fprintf(stderr, "tessera bench warp: line %lld skipped: %s\n", static_cast<long long>(cs->line_number),
                   model.error().ToString().c_str());
      continue;
    }
    const Pose2 T = scan.T_world_vehicle * scan.T_vehicle_sensor;
    const CellBounds region{static_cast<int64_t>(std::floor(T.x_m / o.cell_m)) - gw / 2,
                            static_cast<int64_t>(std::floor(T.y_m / o.cell_m)) - gh / 2, 0, 0};
    const CellBounds grid{region.min_x, region.min_y, region.min_x + gw, region.min_y + gh};

    for (size_t m = 0; m < n_backends; ++m) {
      MethodResult& r = results[m];
      const int64_t t0 = MonotonicNs(), c0 = ProcessCpuNs();
      if (auto s = backends[m]->warpSparse(*model, T, grid, o.cell_m, r.sparse); !s)
        Fail("tessera bench warp: " + r.name + ": " + s.error().ToString());
      r.world->addRuns(r.sparse.runs.data(), r.sparse.runs.size(), r.sparse.values.data(), kClampLogOdds);
      r.times_ms.push_back(MsSince(t0));
      r.cpu_ms.push_back(CpuMsSince(c0));
      r.patch.reset(grid, o.cell_m);  // untimed: the dense form, for the errors
      r.sparse.toDense(r.patch);
    }
    {
      // Exact again at the same pose: a cache hit, the cost of applying stored weights.
      GridPatch again;
      again.reset(grid, o.cell_m);
      const int64_t t0 = MonotonicNs();
      if (auto s = backends[0]->warp(*model, T, again); !s)
        Fail("tessera bench warp: exact: " + s.error().ToString());
      exact_warm_ms.push_back(MsSince(t0));
    }

    remap_result.patch.reset(grid, o.cell_m);
    const double map_ms = remap.prepare(*model, T, remap_result.patch);
    if (map_ms > 0.0) remap_map_ms.push_back(map_ms);
    {
      const int64_t t0 = MonotonicNs(), c0 = ProcessCpuNs();
      remap.warp(*model, remap_result.patch);
      FuseClamped(remap_result.patch.values, remap_result.fused);
      remap_result.times_ms.push_back(MsSince(t0));
      remap_result.cpu_ms.push_back(CpuMsSince(c0));
    }

    const OctomapScan os = MakeOctomapScan(scan, *model, T, o.cell_m);
    {
      const int64_t t0 = MonotonicNs(), c0 = ProcessCpuNs();
      ConfigureTree(persistent_tree, os);
      persistent_tree.insertPointCloud(os.points, os.origin);
      octo_result.times_ms.push_back(MsSince(t0));
      octo_result.cpu_ms.push_back(CpuMsSince(c0));
    }
    {
      octomap::OcTree fresh(o.cell_m);
      ConfigureTree(fresh, os);
      fresh.insertPointCloud(os.points, os.origin);
      octo_result.patch.reset(grid, o.cell_m);
      ReadBack(fresh, octo_result.patch);
    }

    // Errors against exact over the cells any method touched.
    const std::vector<float>& ref = results[0].patch.values;
    std::fill(touched.begin(), touched.end(), uint8_t{0});
    for (const MethodResult& r : results)
      for (size_t k = 0; k < touched.size(); ++k) touched[k] |= r.patch.values[k] != 0.0f;
    // Cells at 3 m or more: away from where line drawing overcounts (docs/warp.md).
    std::vector<uint8_t> far(touched.size());
    for (int64_t gy = 0; gy < gh; ++gy)
      for (int64_t gx = 0; gx < gw; ++gx) {
        const double ex = (grid.min_x + gx + 0.5) * o.cell_m - T.x_m, ey = (grid.min_y + gy + 0.5) * o.cell_m - T.y_m;
        far[static_cast<size_t>(gy * gw + gx)] = ex * ex + ey * ey >= 9.0;
      }
    for (MethodResult& r : results) {
      for (size_t k = 0; k < touched.size(); ++k) {
        if (!touched[k]) continue;
        const double d = std::abs(static_cast<double>(r.patch.values[k]) - ref[k]);
        r.err_sum += d;
        r.err_max = std::max(r.err_max, d);
        ++r.err_cells;
        if (far[k]) r.far_err_sum += d, ++r.far_err_cells;
      }
    }
    ++done;
  }
  if (done == 0) throw CLI::ValidationError("--log", "no usable scan in " + o.log);

  // --- Report --------------------------------------------------------------------------
  nlohmann::json j;
  j["machine"] = MachineDescription();
  j["commit"] = CommitDescription();
  j["grid"] = {{"width_m", grid_w_m}, {"height_m", grid_h_m}, {"cell_m", o.cell_m}, {"width_cells", gw},
               {"height_cells", gh}};
  j["results"] = nlohmann::json::array();
  std::printf("%d scans from %s into %lld x %lld cells of %g m (%s)\n", done, o.log.c_str(),
              static_cast<long long>(gw), static_cast<long long>(gh), o.cell_m, o.grid_m.c_str());
  std::printf("%-14s %14s %14s %11s %11s %15s %15s\n", "method", "mean_abs_err", "max_abs_err", "median_ms", "p90_ms",
              "mean_err_>=3m", "median_cpu_ms");
  for (size_t m = 0; m < results.size(); ++m) {
    const MethodResult& r = results[m];
    if (m == 0 && !exact_listed) continue;
    const double mean = r.err_cells > 0 ? r.err_sum / static_cast<double>(r.err_cells) : 0.0;
    const double median = Percentile(r.times_ms, 0.5), p90 = Percentile(r.times_ms, 0.9);
    const double median_cpu = Percentile(r.cpu_ms, 0.5);
    j["results"].push_back({{"name", r.name},
                            {"mean_abs_err", mean},
                            {"max_abs_err", r.err_max},
                            {"median_ms", median},
                            {"p90_ms", p90},
                            {"median_cpu_ms", median_cpu}});
    const double far_mean = r.far_err_cells > 0 ? r.far_err_sum / static_cast<double>(r.far_err_cells) : 0.0;
    std::printf("%-14s %14.4f %14.3f %11.3f %11.3f %15.4f %15.3f\n", r.name.c_str(), mean, r.err_max, median, p90, far_mean,
                median_cpu);
  }
  std::printf("error cells (touched by any method, all scans): %lld, of which %lld at 3 m or more\n",
              static_cast<long long>(results[0].err_cells), static_cast<long long>(results[0].far_err_cells));
  std::printf("exact with its weights cached (same pose again): median %.3f ms, p90 %.3f ms\n",
              Percentile(exact_warm_ms, 0.5), Percentile(exact_warm_ms, 0.9));
  std::printf("opencv-remap map building (untimed above): median %.3f ms over %zu builds\n",
              Percentile(remap_map_ms, 0.5), remap_map_ms.size());
  std::printf("octomap persistent tree after %d scans: %zu nodes, %.1f MB\n", done, persistent_tree.size(),
              static_cast<double>(persistent_tree.memoryUsage()) / 1e6);

  std::ofstream out(o.json);
  out << j.dump(2) << "\n";
  out.close();
  if (!out) Fail("tessera bench warp: cannot write " + o.json);
}

}  // namespace

void AddBenchWarpCommand(CLI::App& bench) {
  auto o = std::make_shared<BenchWarpCliOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "warp", "Warp backends against the exact map overlay on real scans (paper 000, Table I); see docs/warp.md");
  cmd->add_option("--log", o->log, "CARMEN log (.log or .log.gz)")->required();
  cmd->add_option("--backend", o->backends, "backends, comma-separated (exact,sampling,line,cpu,gl) or 'all'")
      ->required();
  cmd->add_option("--scans", o->scans, "number of scans to replay from the start of the log")->capture_default_str();
  cmd->add_option("--grid-m", o->grid_m, "grid extent WxH in metres, centred on the sensor")->capture_default_str();
  cmd->add_option("--cell-m", o->cell_m, "cell size in metres")->capture_default_str();
  cmd->add_option("--json", o->json, "output JSON file")->required();
  cmd->callback([o] { RunBenchWarp(*o); });
}

}  // namespace tessera
