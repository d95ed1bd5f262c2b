#include "fusion/CpuWarp.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "core/Check.h"
#include "core/FastAtan2.h"
#include "fusion/ModelFootprint.h"

namespace tessera {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Vec {
  double x, y;
};
inline double Cross(const Vec& a, double px, double py) { return a.x * py - a.y * px; }
inline Vec Dir(double angle) { return {std::cos(angle), std::sin(angle)}; }

// floor() of a value well inside the int64 range, without the libm call that the x86-64
// baseline makes of std::floor (SSE2 has no rounding instruction): truncate, then step
// down where truncation rounded up. Per near cell this was a fifth of the work.
inline double FloorSmall(double x) {
  const double t = static_cast<double>(static_cast<int64_t>(x));
  return t > x ? t - 1.0 : t;
}

// Open interval of the row parameter t (t = cell index along the row).
struct Span {
  double lo, hi;
  bool empty() const { return !(lo < hi); }
};
inline Span Intersect(Span a, Span b) { return {std::max(a.lo, b.lo), std::min(a.hi, b.hi)}; }
// Where f0 + t * f1 > c.
inline Span Above(double f0, double f1, double c) {
  if (f1 > 0) return {(c - f0) / f1, kInf};
  if (f1 < 0) return {-kInf, (c - f0) / f1};
  return f0 > c ? Span{-kInf, kInf} : Span{kInf, -kInf};
}

}  // namespace

Status CpuWarpOptions::validate() const {
  if (thread_count < 0 || thread_count > 256)
    return MakeError(ErrorKind::kInvalidArgument, "thread_count must be in 0..256 (0: one per hardware thread)");
  if (rows_per_task < 1 || rows_per_task > 65536)
    return MakeError(ErrorKind::kInvalidArgument, "rows_per_task must be in 1..65536");
  if (!(near_radius_cells >= 0.0) || near_radius_cells > 64.0)
    return MakeError(ErrorKind::kInvalidArgument, "near_radius_cells must be in [0, 64]");
  if (max_samples_per_axis < 1 || max_samples_per_axis > 256)
    return MakeError(ErrorKind::kInvalidArgument, "max_samples_per_axis must be in 1..256");
  return OkStatus();
}

// A fixed set of worker threads that run one indexed task set at a time with the
// caller. Tasks are handed out through an atomic counter, so a slow (preempted)
// thread does not hold the others up; and the caller waits only for workers that
// joined the task set, not for one that has not woken yet (on a loaded machine a
// worker can wait milliseconds for a core: the caller then does all the tasks itself).
//
// A warp is several short task sets in a row (copy, table, rows; 0.3 ms in all for a
// 361-beam scan). Waking a sleeping thread through the kernel costs tens of
// microseconds on a virtual machine, per task set, which ate most of what the second
// thread saved. So a worker that finished a set spins (with a pause) for up to
// kSpin before it sleeps, and the caller spins the same way for the workers that
// joined before it blocks; wake() at the start of a warp gets a sleeping worker
// spinning while the caller still does the serial part.
class CpuWarp::Pool {
 public:
  explicit Pool(int threads) {
    for (int i = 1; i < threads; ++i) workers_.emplace_back([this] { loop(); });
  }
  ~Pool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (std::thread& t : workers_) t.join();
  }
  int size() const { return static_cast<int>(workers_.size()) + 1; }

  // Rouses sleeping workers so that they spin for the task sets about to come.
  void wake() {
    if (workers_.empty()) return;
    bool sleeping;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      sleeping = sleepers_ > 0;
      if (sleeping) ++rouse_;
    }
    if (sleeping) wake_.notify_all();
  }

  // Calls task(i) for every i in [0, count) and returns when all calls are done.
  void run(int64_t count, const std::function<void(int64_t)>& task) {
    open(count, task);
    close();
  }
  // The same in two halves, so that the caller can do other work while the workers
  // start on the set: open() hands the set out, close() has the caller take what is
  // left and returns when all calls are done. `task` must live until close(); every
  // open() is followed by close() (TaskSet below).
  void open(int64_t count, const std::function<void(int64_t)>& task) {
    TESSERA_CHECK(open_task_ == nullptr);
    open_task_ = &task;
    open_count_ = count;
    if (workers_.empty() || count <= 1) return;
    bool sleeping;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      task_ = &task;
      count_ = count;
      next_.store(0, std::memory_order_relaxed);
      generation_.fetch_add(1, std::memory_order_release);
      sleeping = sleepers_ > 0;
    }
    if (sleeping) wake_.notify_all();
  }
  void close() {
    TESSERA_CHECK(open_task_ != nullptr);
    const std::function<void(int64_t)>& task = *open_task_;
    const int64_t count = open_count_;
    open_task_ = nullptr;
    if (workers_.empty() || count <= 1) {
      for (int64_t i = 0; i < count; ++i) task(i);
      return;
    }
    drain(task, count);
    // Every task is taken: close the set (no worker joins it from now on) and wait for
    // those that joined to finish the tasks they took.
    {
      std::lock_guard<std::mutex> lock(mutex_);
      task_ = nullptr;
    }
    if (Spin([this] { return active_.load(std::memory_order_acquire) == 0; })) return;
    std::unique_lock<std::mutex> lock(mutex_);
    caller_waiting_ = true;
    done_.wait(lock, [this] { return active_.load(std::memory_order_relaxed) == 0; });
    caller_waiting_ = false;
  }
  // An open() that close()s when it goes out of scope, if nobody did before.
  class TaskSet {
   public:
    TaskSet(Pool& pool, int64_t count, const std::function<void(int64_t)>& task) : pool_(&pool) {
      pool.open(count, task);
    }
    ~TaskSet() { wait(); }
    TaskSet(const TaskSet&) = delete;
    TaskSet& operator=(const TaskSet&) = delete;
    void wait() {
      if (pool_ != nullptr) std::exchange(pool_, nullptr)->close();
    }

   private:
    Pool* pool_;
  };

 private:
  static constexpr std::chrono::microseconds kSpin{200};
  // Polls done() with a pause between tries until it holds (true) or kSpin passed.
  template <typename Done>
  static bool Spin(Done done) {
    const auto until = std::chrono::steady_clock::now() + kSpin;
    for (int i = 0;; ++i) {
      if (done()) return true;
      if ((i & 63) == 63 && std::chrono::steady_clock::now() >= until) return false;
#if defined(__x86_64__) || defined(__i386__)
      __builtin_ia32_pause();
#endif
    }
  }
  void drain(const std::function<void(int64_t)>& task, int64_t count) {
    for (int64_t i; (i = next_.fetch_add(1, std::memory_order_relaxed)) < count;) task(i);
  }
  void loop() {
    uint64_t seen = 0, roused = 0;
    for (;;) {
      const std::function<void(int64_t)>* task = nullptr;
      int64_t count = 0;
      Spin([&] { return generation_.load(std::memory_order_acquire) != seen; });
      {
        std::unique_lock<std::mutex> lock(mutex_);
        // Sleeps unless a set was opened since the last one; a rouse() ends the sleep
        // into another spin.
        ++sleepers_;
        wake_.wait(lock, [&] {
          return stop_ || generation_.load(std::memory_order_relaxed) != seen || rouse_ != roused;
        });
        --sleepers_;
        if (stop_) return;
        roused = rouse_;
        if (generation_.load(std::memory_order_relaxed) == seen) continue;  // roused: spin
        seen = generation_.load(std::memory_order_relaxed);
        if (task_ == nullptr) continue;  // that set is closed already
        task = task_;
        count = count_;
        active_.fetch_add(1, std::memory_order_relaxed);
      }
      drain(*task, count);
      std::lock_guard<std::mutex> lock(mutex_);
      if (active_.fetch_sub(1, std::memory_order_acq_rel) == 1 && caller_waiting_) done_.notify_one();
    }
  }

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::atomic<uint64_t> generation_{0};  // written under mutex_, polled without it
  uint64_t rouse_ = 0;                   // wake() calls that found a sleeper
  int sleepers_ = 0;                     // workers blocked on wake_
  bool stop_ = false;
  bool caller_waiting_ = false;          // the caller is blocked on done_
  std::atomic<int> active_{0};           // workers inside the open task set (changed under mutex_)
  const std::function<void(int64_t)>* task_ = nullptr;  // the open task set; null when closed
  int64_t count_ = 0;
  const std::function<void(int64_t)>* open_task_ = nullptr;  // the caller's side of open()/close()
  int64_t open_count_ = 0;
  std::atomic<int64_t> next_{0};
};

// Everything one warp precomputes, in the field-of-view frame (x axis on the middle
// of the field of view, beams renumbered counter-clockwise as j = 0..count-1).
struct CpuWarp::Scan {
  int count = 0;
  double inc = 0.0;         // angular slot of one beam (rad, > 0)
  double half_width = 0.0;  // half of a beam's angular footprint (rad)
  double first_centre = 0.0;
  // What the inner loop reads per beam, packed into one cache line.
  struct Beam {
    Vec lo, hi;             // clockwise and counter-clockwise edge rays
    const double* prefix;   // prefix[k] = sum of the first k cells, k = 0..cells (null unless wide_box)
    const float* padded;    // padded[k + 1] = cell k for k = -1..cells + 1 (0 outside)
    int cells;              // informative cells (>= 1; the rest are 0)
  };
  std::vector<Beam> beam;
  std::vector<Vec> lo_edge, hi_edge;  // per beam: its clockwise and counter-clockwise edge rays
  std::vector<Vec> slot;              // count + 1 slot boundaries; slot s is [slot[s], slot[s+1])
  // The beam geometry the three arrays above (and edge_sum) were computed for.
  int geometry_count = -1;
  double geometry_increment = 0.0, geometry_aperture = 0.0;
  std::vector<int> cells;             // per beam: informative cells (the rest are 0)
  std::vector<size_t> offset;         // per beam: copied cells of the beams before it (count + 1)
  // Every beam's cells with a 0 before and two after, beam after beam. Floats, as in the
  // model (exact): half the bytes of doubles, and the row walk reads them from every
  // beam, so the smaller table stays nearer the cores.
  std::vector<float> padded_values;
  std::vector<double> prefix_values;  // every beam's prefix sums (only for grid cells wider than radial ones)
  std::vector<double> reciprocal;     // reciprocal[n] = 1 / n, n = 0..count (a division per near cell otherwise)
  std::vector<double> reach;          // per beam: radius (m) beyond which a cell centre sees 0
  std::vector<double> zero_r2;        // index s+1: a cell of slot s at rho^2 >= this is 0
  std::vector<double> slot_zero;      // index s + extra slots: the zero radius (m) of slot s, polygon slots
  std::vector<double> reach_limit;    // index d-2: no beam d >= 2 slots away weighs on a cell beyond this (m)
  // Near summed-area table, beam-major: (count + 1) columns of (near cells + 1); column j
  // holds, per radial cell k, the sum over beams b < j of their cumulative sums at k. A
  // near cell reads two columns at k and k + 1 (two cache lines), and building it is a
  // vector add of whole columns, beam after beam.
  std::vector<double> sat;
  std::vector<Vec> edge_sum;          // count + 1 running sums of lo_edge - hi_edge
  std::vector<Vec> poly;              // candidate polygon, in patch cell coordinates
  std::vector<int> block_start, block_edges;  // polygon edges by row block (CSR)
  std::vector<std::vector<std::array<int64_t, 2>>> row_ranges;  // sparse output: candidate ranges per row
  std::vector<std::vector<float>> block_values;                  // sparse output: values per row block
  int model_beam(int j) const { return ccw ? j : count - 1 - j; }
  bool ccw = true;
};

CpuWarp::CpuWarp(CpuWarpOptions options) : options_(options), scan_(std::make_unique<Scan>()) {
  if (!options_.validate()) return;
  int threads = options_.thread_count;
  if (threads == 0) threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  pool_ = std::make_unique<Pool>(threads);
}

CpuWarp::~CpuWarp() = default;

int CpuWarp::threadCount() const { return pool_ ? pool_->size() : 0; }

Status CpuWarp::warp(const PolarModel& model, const Pose2& T_world_sensor, GridPatch& out) {
  if (!(out.cell_m > 0.0) || !std::isfinite(out.cell_m))
    return MakeError(ErrorKind::kInvalidArgument, "patch cell_m must be finite and > 0");
  if (!out.region.empty() && out.values.size() != static_cast<size_t>(out.width() * out.height()))
    return MakeError(ErrorKind::kInconsistent, "patch values do not match its region");
  return run(model, T_world_sensor, out.region, out.cell_m, &out, nullptr);
}

Status CpuWarp::warpSparse(const PolarModel& model, const Pose2& T_world_sensor, const CellBounds& clip, double cell_m,
                           SparsePatch& out) {
  out.clear(cell_m);
  if (!(cell_m > 0.0) || !std::isfinite(cell_m))
    return MakeError(ErrorKind::kInvalidArgument, "cell_m must be finite and > 0");
  return run(model, T_world_sensor, clip, cell_m, nullptr, &out);
}

Status CpuWarp::run(const PolarModel& model, const Pose2& T_world_sensor, const CellBounds& clip, double cell_m,
                    GridPatch* dense, SparsePatch* sparse) {
  if (auto s = options_.validate(); !s) return s;
  if (auto s = model.beams().validate(); !s) return s;
  if (auto s = model.radial().validate(); !s) return s;
  if (!T_world_sensor.isFinite()) return MakeError(ErrorKind::kInvalidArgument, "T_world_sensor is not finite");
  if (clip.empty()) {
    if (dense != nullptr) dense->values.clear();
    return OkStatus();
  }

  pool_->wake();  // a sleeping worker spins from now on: the task sets below follow within microseconds
  const BeamGeometry& g = model.beams();
  const RadialGeometry& rg = model.radial();
  Scan& sc = *scan_;
  const int count = g.beam_count;
  sc.count = count;
  sc.ccw = g.angle_increment_rad >= 0.0;
  sc.inc = count > 1 ? std::abs(g.angle_increment_rad) : g.beam_aperture_rad;
  // Footprints wider than the spacing overlap; like SamplingWarp, the nearer beam wins.
  sc.half_width = 0.5 * std::min(g.beam_aperture_rad, sc.inc);
  sc.first_centre = -0.5 * (count - 1) * sc.inc;
  // Edge and slot directions depend only on the beam geometry: recomputed (1,100
  // sincos for 361 beams) only when it changes, as for a new sensor.
  if (sc.geometry_count != count || sc.geometry_increment != g.angle_increment_rad ||
      sc.geometry_aperture != g.beam_aperture_rad) {
    sc.geometry_count = count;
    sc.geometry_increment = g.angle_increment_rad;
    sc.geometry_aperture = g.beam_aperture_rad;
    sc.lo_edge.resize(count);
    sc.hi_edge.resize(count);
    sc.slot.resize(count + 1);
    for (int j = 0; j < count; ++j) {
      const double c = sc.first_centre + j * sc.inc;
      sc.lo_edge[j] = Dir(c - sc.half_width);
      sc.hi_edge[j] = Dir(c + sc.half_width);
      sc.slot[j] = Dir(c - 0.5 * sc.inc);
    }
    sc.slot[count] = Dir(sc.first_centre + (count - 0.5) * sc.inc);
    sc.reciprocal.resize(count + 1);
    sc.reciprocal[0] = 0.0;
    for (int n = 1; n <= count; ++n) sc.reciprocal[n] = 1.0 / n;
    sc.edge_sum.resize(count + 1);
    sc.edge_sum[0] = {0.0, 0.0};
    for (int j = 0; j < count; ++j)
      sc.edge_sum[j + 1] = {sc.edge_sum[j].x + sc.lo_edge[j].x - sc.hi_edge[j].x,
                            sc.edge_sum[j].y + sc.lo_edge[j].y - sc.hi_edge[j].y};
  }
  sc.cells.resize(count);
  sc.beam.resize(count);

  // Each beam's extent. The model caches them, so this is free when another consumer
  // (the fuser's footprint, another backend) already asked; otherwise it is a scan of
  // every beam's trailing zeros (2.4 MB for a SICK scan to 81.9 m, about 0.3 ms from
  // memory on one core), then shared out over the pool.
  if (model.extentsCached()) {
    for (int j = 0; j < count; ++j) sc.cells[j] = model.extent(sc.model_beam(j));
  } else {
    constexpr int kBeamsPerTask = 64;
    pool_->run((count + kBeamsPerTask - 1) / kBeamsPerTask, [&](int64_t task) {
      const int end = std::min<int>(count, static_cast<int>(task + 1) * kBeamsPerTask);
      for (int j = static_cast<int>(task) * kBeamsPerTask; j < end; ++j) sc.cells[j] = model.extent(sc.model_beam(j));
    });
  }

  const double dx = cell_m;
  const double h = 0.5 * dx;
  const double r0 = rg.first_range_m, dr = rg.cell_m, inv_dr = 1.0 / rg.cell_m;
  const double hu = h * inv_dr;  // half the cell, in radial cells
  // Beyond rho1 a cell's footprint spans at most its own beam slot and the two beside it.
  const double sin_inc = std::sin(std::min(sc.inc, 0.5 * M_PI));
  const double rho1 = count > 1 ? h / sin_inc : 0.0;
  std::vector<double>& reach = sc.reach;
  reach.resize(count);
  double reach_max = 0.0;
  for (int j = 0; j < count; ++j) {
    reach[j] = sc.cells[j] > 0 ? r0 + sc.cells[j] * dr + h : 0.0;  // cell centres past it see 0
    reach_max = std::max(reach_max, reach[j]);
  }
  if (reach_max <= 0.0) {
    if (dense != nullptr) std::fill(dense->values.begin(), dense->values.end(), 0.0f);
    return OkStatus();
  }
  // The window walked: all of a dense patch; for sparse output only the part of the
  // clip the sector can reach, so a large grid costs no more than a small one.
  const CellBounds region =
      dense != nullptr ? clip : Intersect(clip, SectorFootprint(g, reach_max, T_world_sensor, cell_m));
  if (region.empty()) return OkStatus();
  // Per beam, its informative cells (up to what the window can reach) copied into
  // one buffer with a 0 before and two after, and when grid cells are wider than
  // radial cells their prefix sums (in double: a difference of two large sums must
  // still resolve a cell's value). One buffer for all beams, reused across scans: no
  // per-beam allocation, and only the informative part of the model is read.
  const bool wide_box = !(0.5 * cell_m * (1.0 / rg.cell_m) <= 0.5);  // hu below, computed the same way
  // Only the cells the window can reach are copied: a beam with no return keeps its
  // no-impact value out to the maximum range (81.9 m, 1,639 cells), far past a 60 m x
  // 30 m grid. Cells (and near-cell samples) of the window lie within its farthest
  // corner plus a cell; two more radial cells for the box.
  double corner2 = 0.0;
  for (const int64_t cx : {region.min_x, region.max_x})
    for (const int64_t cy : {region.min_y, region.max_y}) {
      const double ddx = static_cast<double>(cx) * cell_m - T_world_sensor.x_m;
      const double ddy = static_cast<double>(cy) * cell_m - T_world_sensor.y_m;
      corner2 = std::max(corner2, ddx * ddx + ddy * ddy);
    }
  const double reachable = std::ceil(std::max(0.0, std::sqrt(corner2) + 2.0 * cell_m - rg.first_range_m) / rg.cell_m) + 2.0;
  const int copy_limit = static_cast<int>(std::min(reachable, static_cast<double>(rg.cell_count)));
  // Offsets first (serial, one add per beam), then the copies, prefix sums and the near
  // summed-area table's columns beam by beam on the pool: the copy is where the model's
  // memory is first read (about a fifth of a warp on one core), and per beam it is
  // independent, so it need not run on the caller alone.
  sc.offset.resize(count + 1);
  sc.offset[0] = 0;
  for (int j = 0; j < count; ++j)
    sc.offset[j + 1] = sc.offset[j] + static_cast<size_t>(std::max(std::min(sc.cells[j], copy_limit), 1));
  const size_t total_cells = sc.offset[count];
  sc.padded_values.resize(total_cells + 3 * static_cast<size_t>(count));
  if (wide_box) sc.prefix_values.resize(total_cells + static_cast<size_t>(count));

  // For cells nearer than rho1: per radial cell k the sum over beams b < j of their
  // cumulative sums at k (a summed-area table), and the running sum of the beams'
  // edge-difference vectors (cross(D[j1] - D[j0], p) = sum of their angular weights).
  // Past the longest beam every cumulative sum is constant: that bounds the table (and
  // run_cum clamps to it), whatever rho1 is for very fine beams.
  const int longest = *std::max_element(sc.cells.begin(), sc.cells.end());
  const int near_cells =
      std::max(1, std::min(static_cast<int>(std::min(std::ceil((rho1 - r0) * inv_dr + hu), 1e9)) + 2, longest + 2));
  const size_t stride = static_cast<size_t>(near_cells) + 1;  // one column of the table
  sc.sat.resize(static_cast<size_t>(count + 1) * stride);
  constexpr int kCopyBeamsPerTask = 32, kPrefetchBeamsAhead = 4, kMaxPrefetchCells = 512;
  const std::function<void(int64_t)> copy_task = [&](int64_t task) {
    const int end = std::min<int>(count, static_cast<int>(task + 1) * kCopyBeamsPerTask);
    for (int j = static_cast<int>(task) * kCopyBeamsPerTask; j < end; ++j) {
      // Beams lie a model row apart (6.5 KB for a SICK scan), a page or more, which the
      // hardware prefetcher does not cross: ask for a beam a few ahead.
      if (const int ahead = j + kPrefetchBeamsAhead; ahead < end) {
        const char* next = reinterpret_cast<const char*>(model.beam(sc.model_beam(ahead)));
        const int bytes = std::min(std::min(sc.cells[ahead], copy_limit), kMaxPrefetchCells) * 4;
        for (int at = 0; at < bytes; at += 64) __builtin_prefetch(next + at);
      }
      const float* v = model.beam(sc.model_beam(j));
      float* q = sc.padded_values.data() + sc.offset[j] + 3 * static_cast<size_t>(j);
      const int n = std::min(sc.cells[j], copy_limit), m = std::max(n, 1);  // an empty beam is one cell of 0
      q[0] = 0.0f;
      std::copy(v, v + n, q + 1);
      std::fill(q + n + 1, q + m + 3, 0.0f);
      const double* prefix = nullptr;
      if (wide_box) {
        double* p = sc.prefix_values.data() + sc.offset[j] + static_cast<size_t>(j);
        p[0] = 0.0;
        double acc = 0.0;
        for (int k = 0; k < n; ++k) p[k + 1] = (acc += v[k]);
        if (n == 0) p[1] = 0.0;
        prefix = p;
      }
      sc.beam[j] = {sc.lo_edge[j], sc.hi_edge[j], prefix, q, m};
      // Column j + 1 of the table: beam j's cumulative sum over its first min(k, m) cells.
      double* column = sc.sat.data() + (j + 1) * stride;
      double acc = 0.0;
      for (int k = 0; k <= near_cells; ++k) {
        column[k] = acc;
        if (k < m) acc += q[k + 1];
      }
    }
  };
  // The workers copy while the caller works out the candidate cells below (which read
  // only the extents), then joins the copy.
  Pool::TaskSet copy(*pool_, (count + kCopyBeamsPerTask - 1) / kCopyBeamsPerTask, copy_task);

  // Slots that tile the whole turn (a spinning lidar) have the first and the last
  // beam as neighbours across the seam at +-pi.
  const bool wrap = count > 1 && count * sc.inc >= 2.0 * M_PI - 1e-9;
  auto wrapped = [&](int j) { return j < 0 ? j + count : (j >= count ? j - count : j); };
  // Zero radius of each slot s (-1..count), Z_s: a cell centred in slot s at rho gets
  // a positive weight from beam j, d = |s - j| slots away, only if rho < L(d): L is
  // unbounded for d <= 1; for d >= 2 the beam's nearer edge is at least (d - 1) slots
  // round from the centre, which must be within dx/2 of it, so L(d) = (dx/2) /
  // sin((d - 1) inc), and 0 once (d - 1) inc >= pi/2 (a beam that far round has a
  // negative weight). And beam j is 0 beyond reach_j. So Z_s = max_j min(reach_j, L(d)).
  // This is what lets the candidate polygon follow the walls near the sensor, where a
  // cell spans many beams (the disc of radius rho1 around the sensor used to be walked
  // whole: in a corridor most of it lies behind the walls). Terms below the radius of
  // the supersampled disc do not matter (it is walked anyway). Full turns keep the
  // simpler bound (the disc of rho1).
  sc.zero_r2.resize(count + 2);
  int extra_slots = 1;  // slots of the candidate polygon beyond each edge of the field of view
  if (wrap) {
    for (int s = -1; s <= count; ++s) {
      double r = 0.0;
      for (int j = s - 1; j <= s + 1; ++j) r = std::max(r, reach[wrapped(j)]);
      sc.zero_r2[s + 1] = std::max(rho1 * rho1, r * r);
    }
  } else {
    const double near_floor = options_.near_radius_cells * dx;
    sc.reach_limit.clear();  // L(d) for d = 2, 3, ... while it matters
    for (int d = 2; d <= count + 1; ++d) {
      const double a = (d - 1) * sc.inc;
      if (a >= 0.5 * M_PI) break;
      const double l = h / std::sin(a) * (1.0 + 1e-9) + 1e-12;  // rounded up
      if (l < near_floor) break;
      sc.reach_limit.push_back(l);
    }
    const int d_max = 1 + static_cast<int>(sc.reach_limit.size());
    // Near the sensor a cell up to d_max slots outside the field of view still touches
    // its edge beam: the polygon gets that many slots beyond each edge.
    extra_slots = d_max;
    sc.slot_zero.resize(static_cast<size_t>(count + 2 * extra_slots));
    for (int s = -extra_slots; s < count + extra_slots; ++s) {
      double z = 0.0;
      for (int j = std::max(0, s - 1); j <= std::min(count - 1, s + 1); ++j) z = std::max(z, reach[j]);
      for (int d = 2; d <= d_max; ++d) {
        const double l = sc.reach_limit[d - 2];
        if (l <= z) break;  // L falls with d: no further beam can raise z
        if (s - d >= 0 && s - d < count) z = std::max(z, std::min(reach[s - d], l));
        if (s + d >= 0 && s + d < count) z = std::max(z, std::min(reach[s + d], l));
      }
      sc.slot_zero[static_cast<size_t>(s + extra_slots)] = z;
    }
    // The walk's slots: -1 stands for every slot before the first (their bounds only
    // fall with the distance), count for every one after.
    for (int s = -1; s <= count; ++s) {
      const double z = sc.slot_zero[static_cast<size_t>(s + extra_slots)];
      sc.zero_r2[s + 1] = z * z;
    }
  }

  // The field of view, edge to edge, for clipping rows.
  const double fov = (count - 1) * sc.inc + 2.0 * sc.half_width;
  const Vec fov_cw = Dir(-0.5 * fov), fov_ccw = Dir(0.5 * fov);
  const double clip_margin = dx * M_SQRT2 + 1e-9;  // a cell whose square can touch the edge stays in
  const double near_r = options_.near_radius_cells * dx;
  const double near_r2 = near_r * near_r;
  const bool check_aperture = sc.half_width < 0.5 * sc.inc - 1e-12;
  const double slot0 = sc.first_centre - 0.5 * sc.inc;

  const double mid = 0.5 * (g.first_angle_rad + g.angleOf(count - 1));
  const Pose2 T_world_fov = T_world_sensor * Pose2{0.0, 0.0, mid};
  const Pose2 T_fov_world = T_world_fov.inverse();
  const Eigen::Matrix2d R = T_fov_world.rotation();
  const Eigen::Vector2d tr = T_fov_world.translation();
  const Vec ex{R(0, 0) * dx, R(1, 0) * dx};  // one cell east, in the FOV frame
  const Vec ey{R(0, 1) * dx, R(1, 1) * dx};  // one cell north
  const int64_t rows = region.max_y - region.min_y;
  const int64_t per = options_.rows_per_task;
  const int64_t blocks = (rows + per - 1) / per;

  // Candidate cells, a superset of those that can be non-zero:
  //  (a) the supersampled disc next to the sensor, clipped to the field of view;
  //  (b) a cell of slot s is non-zero only if rho < Z_s (the zero radius above): the
  //      star polygon over slots -extra..count-1+extra with slot s out to Z_s + dx
  //      (vertices pushed out by 1/cos(inc/2) so each chord lies outside its arc),
  //      scan-converted per row from its edges, bucketed by row block.
  // Slots too wide for chords, or a polygon that would wrap a full turn, fall back to
  // the clipped discs of radius max(rho1, near radius) and of the largest reach.
  const bool use_polygon = !wrap && sc.inc <= 0.2 && (count + 2 * extra_slots) * sc.inc < 2.0 * M_PI - 1e-9;
  // (With the polygon the near disc is only the supersampled cells': the zero radii
  // above already bound the cells nearer than rho1.)
  const double near_clip_r = (use_polygon ? near_r : std::max(rho1, near_r)) + 2.0 * dx;
  const double far_clip_r = reach_max + dx;
  sc.poly.clear();
  if (use_polygon) {
    const double push = 1.0 / std::cos(0.5 * sc.inc);
    // FOV frame -> patch cell coordinates (cell (min_x + i, min_y + r) has its centre at (i, r)).
    const Eigen::Matrix2d R_world_fov = T_world_fov.rotation();
    const Eigen::Vector2d t_world_fov = T_world_fov.translation();
    auto add = [&](const Vec& dir, double radius) {
      const Eigen::Vector2d w = R_world_fov * Eigen::Vector2d(radius * dir.x, radius * dir.y) + t_world_fov;
      sc.poly.push_back({w.x() / dx - 0.5 - region.min_x, w.y() / dx - 0.5 - region.min_y});
    };
    // Slot boundary b: the cached directions inside the field of view, computed outside.
    auto boundary = [&](int b) -> Vec { return b < 0 || b > count ? Dir(slot0 + b * sc.inc) : sc.slot[b]; };
    add({1.0, 0.0}, 0.0);
    Vec lo = boundary(-extra_slots);
    for (int s = -extra_slots; s < count + extra_slots; ++s) {
      const double r = (sc.slot_zero[static_cast<size_t>(s + extra_slots)] + dx) * push;
      const Vec hi = boundary(s + 1);
      add(lo, r);
      add(hi, r);
      lo = hi;
    }
    // Edges by row block (CSR): an edge from a to b crosses rows ceil(min y) .. ceil(max y) - 1.
    const size_t n = sc.poly.size();
    auto edge_rows = [&](size_t e, int64_t& r0e, int64_t& r1e) {
      const Vec& a = sc.poly[e];
      const Vec& b = sc.poly[(e + 1) % n];
      const double lo = std::max(std::min(a.y, b.y), -1.0), hi = std::min(std::max(a.y, b.y), rows + 1.0);
      r0e = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(lo)));
      r1e = std::min<int64_t>(rows, static_cast<int64_t>(std::ceil(hi)));  // exclusive
    };
    sc.block_start.assign(blocks + 1, 0);
    for (size_t e = 0; e < n; ++e) {
      int64_t a, b;
      edge_rows(e, a, b);
      if (a >= b) continue;
      for (int64_t k = a / per; k <= (b - 1) / per; ++k) ++sc.block_start[k + 1];
    }
    for (int64_t k = 0; k < blocks; ++k) sc.block_start[k + 1] += sc.block_start[k];
    sc.block_edges.resize(sc.block_start[blocks]);
    std::vector<int> fill(sc.block_start.begin(), sc.block_start.end() - 1);
    for (size_t e = 0; e < n; ++e) {
      int64_t a, b;
      edge_rows(e, a, b);
      if (a >= b) continue;
      for (int64_t k = a / per; k <= (b - 1) / per; ++k) sc.block_edges[fill[k]++] = static_cast<int>(e);
    }
  }

  copy.wait();
  // ...then the running sum over beams, column after column (on the caller: a few
  // microseconds of vector adds, less than handing it to the pool).
  std::fill(sc.sat.begin(), sc.sat.begin() + static_cast<std::ptrdiff_t>(stride), 0.0);
  for (int j = 1; j <= count; ++j) {
    const double* before = sc.sat.data() + (j - 1) * stride;
    double* column = sc.sat.data() + j * stride;
    for (size_t k = 0; k < stride; ++k) column[k] += before[k];
  }

  // Value of the model at a point (point sampling, for the supersampled near cells).
  auto point_value_of = [&](int j, double theta, double rho) -> double {
    if (check_aperture && std::abs(theta - (sc.first_centre + j * sc.inc)) > sc.half_width + 1e-12) return 0.0;
    const double v = (rho - r0) * inv_dr;
    int i = static_cast<int>(v);
    if (static_cast<double>(i) == v) --i;  // cell i covers ]i, i+1]
    if (i < 0 || i >= sc.beam[j].cells) return 0.0;  // the copied cells (an empty beam: one 0)
    return sc.beam[j].padded[i + 1];
  };
  auto point_value = [&](double x, double y) -> double {
    const double rho = std::sqrt(x * x + y * y);
    if (rho <= r0) return 0.0;
    const double theta = FastAtan2(y, x);
    const double f = (theta - slot0) / sc.inc;
    if (!(f >= 0.0) || f > count) return 0.0;
    const int j = static_cast<int>(f);
    if (j == count && !wrap) return 0.0;
    if (j == count) return point_value_of(0, theta - 2.0 * M_PI, rho);
    return point_value_of(j, theta, rho);
  };
  // A near cell: an m x m lattice, m large enough for eq. 21 (m^2 ~ Cartesian / polar
  // cell area) and for a lattice step below one beam footprint and one radial cell at
  // the cell's nearest point.
  auto near_value = [&](double px, double py, double rho) -> float {
    const double rho_min = std::max(rho - h * M_SQRT2, 0.5 * h);
    const double want = std::max({std::sqrt(dx * dx / (std::max(rho, h) * dr * sc.inc)),
                                  dx / (rho_min * 2.0 * sc.half_width), dx / dr});
    const int m = static_cast<int>(std::clamp(std::ceil(want), 1.0, static_cast<double>(options_.max_samples_per_axis)));
    double sum = 0.0;
    for (int a = 0; a < m; ++a) {
      const double fy = (a + 0.5) / m - 0.5;
      for (int b = 0; b < m; ++b) {
        const double fx = (b + 0.5) / m - 0.5;
        sum += point_value(px + fx * ex.x + fy * ey.x, py + fx * ex.y + fy * ey.y);
      }
    }
    return static_cast<float>(sum / (m * m));
  };
  // Integral of beam j's model over radial cells [u - hu, u + hu]: the cumulative sum is
  // piecewise linear, so this is exact for a piecewise-constant model. Branch-free (the
  // clamps are min/max): which side of a cell boundary a cell falls is not predictable.
  auto box = [&](const Scan::Beam& b, double u) -> double {
    const double n = b.cells;
    auto cum = [&](double x) -> double {
      x = std::min(std::max(x, 0.0), n);
      const int k = std::min(static_cast<int>(x), b.cells - 1);
      return b.prefix[k] + (x - k) * (b.prefix[k + 1] - b.prefix[k]);
    };
    return cum(u + hu) - cum(u - hu);
  };
  // Angular weight (times dx) of beam j for the cell at p, and that times its radial box.
  auto beam_weight = [&](const Scan::Beam& b, double px, double py) -> double {
    return std::min(h, Cross(b.lo, px, py)) + std::min(h, -Cross(b.hi, px, py));
  };
  // The same integral when the box is at most one radial cell wide (grid cells no
  // larger than radial cells, the usual case): two cells, read straight from the values.
  // Where the box falls depends on the cell alone, so it is worked out once per cell
  // (RadialBox) for the one to three beams it weighs, not per beam. A beam whose cells
  // end before the box (k >= its cells) reads its two trailing zeros.
  struct RadialBox {
    double u;       // the cell centre's radial position, in radial cells
    int k;          // floor of the box's near end (>= -1): it covers cells k and k + 1
    double wa, wb;  // how much of the box falls in cell k and in cell k + 1
  };
  auto radial_box = [&](double u) -> RadialBox {
    const double lo = std::max(u - hu, -1.0);
    const int k = static_cast<int>(lo + 1.0) - 1;  // floor(lo)
    const double split = k + 1.0, hi = u + hu;
    return {u, k, std::min(split, hi) - lo, std::max(0.0, hi - split)};
  };
  const bool narrow = !wide_box;  // hu <= 0.5
  auto beam_term = [&](int j, double px, double py, const RadialBox& rb) -> double {
    const Scan::Beam& b = sc.beam[j];
    const double weight = std::max(0.0, beam_weight(b, px, py));
    if (!narrow) return weight * box(b, rb.u);
    const int k = std::min(rb.k, b.cells);
    return weight * (rb.wa * b.padded[k + 1] + rb.wb * b.padded[k + 2]);
  };
  // Sum over beams [j0, j1) of their cumulative sums at radial position x (x < near_cells).
  auto run_cum = [&](int j0, int j1, double x) -> double {
    if (x <= 0.0) return 0.0;
    x = std::min(x, near_cells - 1.0);
    const int k = static_cast<int>(x);
    const double* a = sc.sat.data() + static_cast<size_t>(j0) * stride + k;
    const double* b = sc.sat.data() + static_cast<size_t>(j1) * stride + k;
    const double lo = b[0] - a[0];
    return lo + (x - k) * ((b[1] - a[1]) - lo);
  };
  const double scale = 1.0 / (dx * 2.0 * hu);  // 1/dx for the angular weight, 1/(2 hu) for the box

  // Beams either side of its slot that a cell at rho < rho1 can reach (one more for rounding).
  auto near_k = [&](double rho) { return static_cast<int>(std::min<double>(count, h / (rho * sin_inc) + 2.0)); };
  auto slot_of = [&](double px, double py) -> int {
    const double f = FloorSmall((FastAtan2(py, px) - slot0) / sc.inc);
    return static_cast<int>(std::clamp(f, -1.0, static_cast<double>(count)));
  };

  // The beams of positive weight for a near cell, searched around its slot s: [ja, jb]
  // (ja > jb: none).
  auto near_search = [&](int s, double rho, double px, double py, int& ja, int& jb) {
    const int k = near_k(rho);
    ja = std::max(0, s - k), jb = std::min(count - 1, s + k);
    while (ja <= jb && beam_weight(sc.beam[ja], px, py) <= 0.0) ++ja;
    while (jb > ja && beam_weight(sc.beam[jb], px, py) <= 0.0) --jb;
  };
  // A near cell's sum over the beams [ja, jb] of positive weight: the two partial ones
  // and the whole ones between them.
  auto near_sum = [&](int ja, int jb, double px, double py, double u) -> double {
    double sum = 0.0;
    const RadialBox rb = radial_box(u);
    if (ja <= jb) sum += beam_term(ja, px, py, rb);
    if (jb > ja) sum += beam_term(jb, px, py, rb);
    if (jb > ja + 1) {
      // Whole beams: their weights sum to cross(D[jb] - D[ja+1], p); their mean box
      // comes from the summed-area table.
      const Vec d{sc.edge_sum[jb].x - sc.edge_sum[ja + 1].x, sc.edge_sum[jb].y - sc.edge_sum[ja + 1].y};
      const double w_run = Cross(d, px, py);
      const double boxes = run_cum(ja + 1, jb, u + hu) - run_cum(ja + 1, jb, u - hu);
      sum += w_run * boxes * sc.reciprocal[jb - ja - 1];
    }
    return sum;
  };
  // A near cell's beams of positive weight, from its angle: beam j's weight is positive
  // iff the cell's centre lies less than dx/2 outside both its edge rays (if it is
  // dx/2 or more outside one, that term alone is <= -dx/2 and the other <= dx/2; if
  // less, both terms or their sum are > 0 within a quarter turn). With theta the
  // centre's angle and alpha = asin((dx/2) / rho), that is
  //   c_j - w < theta + alpha  and  c_j + w > theta - alpha   (c_j: beam centre, w: half width),
  // an open interval of j computed in O(1). It replaced walking the interval's ends
  // cell by cell (a one-cell step moves them by dx / (rho inc) beams: 11 at 0.5 m),
  // which was most of a warp's instructions. Where a bound falls within kEdgeSlack of
  // a whole beam (angles rounded: atan2 to 3e-9 rad), the weight itself decides, as
  // the walk did; so the interval is exactly the beams of positive weight.
  auto positive = [&](int j, double px, double py) { return beam_weight(sc.beam[j], px, py) > 0.0; };
  const double inv_inc = 1.0 / sc.inc;
  constexpr double kEdgeSlack = 1e-4;  // in beams: 1e-4 x 0.5 deg = 9e-7 rad, 300 x the angle error
  auto near_interval = [&](double px, double py, double rho, int& ja, int& jb) {
    const double x = std::min(1.0, h / rho);
    // asin by its series to x^11 for x <= 1/4 (truncation < 3e-9 rad): rho >= 2 cells.
    const double x2 = x * x;
    const double alpha =
        x <= 0.25 ? x * (1.0 + x2 * (1.0 / 6 + x2 * (3.0 / 40 + x2 * (15.0 / 336 + x2 * (105.0 / 3456 + x2 * (945.0 / 42240))))))
                  : std::asin(x);
    const double theta = FastAtan2(py, px) - sc.first_centre;
    const double lo = (theta - alpha - sc.half_width) * inv_inc;  // j > lo
    const double hi = (theta + alpha + sc.half_width) * inv_inc;  // j < hi
    const double lo_whole = FloorSmall(lo + 0.5), hi_whole = FloorSmall(hi + 0.5);
    ja = static_cast<int>(std::clamp(FloorSmall(lo) + 1.0, 0.0, static_cast<double>(count)));
    jb = static_cast<int>(std::clamp(-FloorSmall(-hi) - 1.0, -1.0, count - 1.0));  // ceil(hi) - 1
    if (std::abs(lo - lo_whole) < kEdgeSlack && lo_whole >= 0.0 && lo_whole < count) {
      const int n = static_cast<int>(lo_whole);
      ja = positive(n, px, py) ? n : n + 1;
    }
    if (std::abs(hi - hi_whole) < kEdgeSlack && hi_whole >= 0.0 && hi_whole < count) {
      const int n = static_cast<int>(hi_whole);
      jb = positive(n, px, py) ? n : n - 1;
    }
  };
  const double rho1_bound2 = rho1 * rho1 * (1.0 + 1e-9);  // r2 below it may have rho < rho1

  using Range = std::array<int64_t, 2>;  // [begin, end) cell indices of a row
  const int64_t w = region.max_x - region.min_x;
  const double wd = static_cast<double>(w);
  auto to_index = [&](double t) { return static_cast<int64_t>(std::floor(std::clamp(t, -2.0, wd + 2.0))); };
  // Cells of a row (first centre p0, FOV frame) within `radius` and the field of view.
  auto clip_disc = [&](double p0x, double p0y, double radius, std::vector<Range>& ranges) {
    const double a = dx * dx, b = p0x * ex.x + p0y * ex.y, c = p0x * p0x + p0y * p0y - radius * radius;
    const double disc = b * b - a * c;
    if (disc <= 0.0) return;
    const double tc = -b / a, half = std::sqrt(disc) / a;
    Span keep{tc - half, tc + half};
    Span gap{kInf, -kInf};
    if (fov <= M_PI) {
      keep = Intersect(keep, Above(Cross(fov_cw, p0x, p0y), Cross(fov_cw, ex.x, ex.y), -clip_margin));
      keep = Intersect(keep, Above(-Cross(fov_ccw, p0x, p0y), -Cross(fov_ccw, ex.x, ex.y), -clip_margin));
    } else {  // the gap behind the sensor is the convex part
      gap = Intersect(Above(Cross(fov_ccw, p0x, p0y), Cross(fov_ccw, ex.x, ex.y), clip_margin),
                      Above(-Cross(fov_cw, p0x, p0y), -Cross(fov_cw, ex.x, ex.y), clip_margin));
    }
    if (keep.empty()) return;
    Range r{std::max<int64_t>(0, to_index(keep.lo)), std::min<int64_t>(w, to_index(keep.hi) + 2)};
    if (!gap.empty()) {  // drop only cells strictly inside the gap
      const int64_t g0 = to_index(gap.lo + 1.0) + 1, g1 = to_index(gap.hi - 1.0) + 1;
      if (g0 < g1) {
        ranges.push_back({std::max(g1, r[0]), r[1]});
        r[1] = std::min(g0, r[1]);
      }
    }
    ranges.push_back(r);
  };

  // Row origin (centre of the row's first cell) in the FOV frame.
  auto row_origin = [&](int64_t r) -> Eigen::Vector2d {  // a value, not an Eigen expression of temporaries
    return R * Eigen::Vector2d((region.min_x + 0.5) * dx, (region.min_y + r + 0.5) * dx) + tr;
  };
  // One row's candidate cells: sorted, disjoint ranges. (Gaps between them must stay
  // out: the walk below is only valid on candidate cells, which is what makes the
  // cells outside the field of view 0.)
  auto row_ranges = [&](int64_t r, std::vector<Range>& ranges, std::vector<double>& xs) {
    const Eigen::Vector2d c0 = row_origin(r);
    const double p0x = c0.x(), p0y = c0.y();
    ranges.clear();
    clip_disc(p0x, p0y, near_clip_r, ranges);
    if (use_polygon) {
      xs.clear();
      const size_t n = sc.poly.size();
      const double y = static_cast<double>(r);
      for (int k = sc.block_start[r / per]; k < sc.block_start[r / per + 1]; ++k) {
        const Vec& a = sc.poly[sc.block_edges[k]];
        const Vec& b = sc.poly[(sc.block_edges[k] + 1) % n];
        if ((a.y <= y && y < b.y) || (b.y <= y && y < a.y)) xs.push_back(a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y));
      }
      std::sort(xs.begin(), xs.end());
      for (size_t k = 0; k + 1 < xs.size(); k += 2) {
        const Range rg{std::max<int64_t>(0, to_index(xs[k])), std::min<int64_t>(w, to_index(xs[k + 1]) + 2)};
        if (rg[0] < rg[1]) ranges.push_back(rg);
      }
    } else {
      clip_disc(p0x, p0y, far_clip_r, ranges);
    }
    std::sort(ranges.begin(), ranges.end());
    size_t kept = 0;
    for (const Range& rg : ranges) {
      if (rg[0] >= rg[1]) continue;
      if (kept > 0 && rg[0] <= ranges[kept - 1][1]) {
        ranges[kept - 1][1] = std::max(ranges[kept - 1][1], rg[1]);
      } else {
        ranges[kept++] = rg;
      }
    }
    ranges.resize(kept);
  };
  // The cells [begin, end) of row r into dst[0 .. end - begin).
  auto fill_cells = [&](int64_t r, int64_t begin, int64_t end, float* dst) {
    const Eigen::Vector2d c0 = row_origin(r);
    const double p0x = c0.x(), p0y = c0.y();
    // The row crosses the ray behind the sensor (angle +-pi) at most once; the
    // incremental walk resynchronises there.
    int64_t seam = -1;
    if (ex.y != 0.0) {
      const double t = -p0y / ex.y;
      if (p0x + t * ex.x < 0.0 && t > -1.0 && t < wd) seam = static_cast<int64_t>(std::floor(t)) + 1;
    }
    {
      bool resync = true;
      int s = -1;
      for (int64_t i = begin; i < end; ++i) {
        const double di = static_cast<double>(i);
        const double px = p0x + di * ex.x, py = p0y + di * ex.y;
        const double r2 = px * px + py * py;
        if (r2 < near_r2) {
          dst[i - begin] = near_value(px, py, std::sqrt(r2));
          resync = true;
          continue;
        }
        if (!wrap && r2 < rho1_bound2) {
          const double rho = std::sqrt(r2);
          if (rho < rho1) {
            int ja, jb;
            near_interval(px, py, rho, ja, jb);
            dst[i - begin] = static_cast<float>(near_sum(ja, jb, px, py, (rho - r0) * inv_dr) * scale);
            resync = true;  // the slot is not walked here
            continue;
          }
        }
        if (resync || i == seam) {
          s = slot_of(px, py);
          resync = false;
        }
        // Usually at most one slot per cell: one branch-free step, then loops that rarely run.
        s += (s < count && Cross(sc.slot[s + 1], px, py) >= 0.0) ? 1 : 0;
        while (s < count && Cross(sc.slot[s + 1], px, py) >= 0.0) ++s;
        while (s >= 0 && Cross(sc.slot[s], px, py) < 0.0) --s;
        if (r2 >= sc.zero_r2[s + 1]) {
          dst[i - begin] = 0.0f;
          continue;
        }
        const double rho = std::sqrt(r2);
        const double u = (rho - r0) * inv_dr;
        const RadialBox rb = radial_box(u);
        double sum = 0.0;
        if (rho >= rho1) {
          // The cell's own beam, and a neighbour only when the cell is within dx/2 of the
          // slot boundary on that side (beyond rho1 no other beam can reach the cell).
          if (wrap) {
            const int c = wrapped(s);
            sum = beam_term(c, px, py, rb) + beam_term(wrapped(c - 1), px, py, rb) + beam_term(wrapped(c + 1), px, py, rb);
          } else {
            if (s >= 0 && s < count) sum += beam_term(s, px, py, rb);
            if (s >= 1 && Cross(sc.slot[s], px, py) < h) sum += beam_term(s - 1, px, py, rb);
            if (s + 1 < count && -Cross(sc.slot[s + 1], px, py) < h) sum += beam_term(s + 1, px, py, rb);
          }
        } else if (wrap && (s - near_k(rho) < 0 || s + near_k(rho) >= count)) {
          // Near the sensor, across the seam of a full turn: beam by beam.
          const int k = std::min(near_k(rho), (count - 1) / 2);
          for (int j = s - k; j <= s + k; ++j) sum += beam_term(wrapped(j), px, py, rb);
        } else {  // near the sensor a cell spans many beams: two partial ones and a run between
          int ja, jb;
          near_search(s, rho, px, py, ja, jb);
          sum = near_sum(ja, jb, px, py, u);
        }
        dst[i - begin] = static_cast<float>(sum * scale);
      }
    }
  };

  if (dense != nullptr) {
    pool_->run(blocks, [&](int64_t task) {
      std::vector<Range> ranges;
      std::vector<double> xs;
      ranges.reserve(16);
      xs.reserve(64);
      const int64_t end = std::min(rows, (task + 1) * per);
      for (int64_t r = task * per; r < end; ++r) {
        float* row = dense->values.data() + r * w;
        row_ranges(r, ranges, xs);
        int64_t done = 0;  // cells [0, done) are written
        for (const Range& range : ranges) {
          std::fill(row + done, row + range[0], 0.0f);
          fill_cells(r, range[0], range[1], row + range[0]);
          done = range[1];
        }
        std::fill(row + done, row + w, 0.0f);
      }
    });
    return OkStatus();
  }
  // Sparse, in one pass over row blocks: each block writes its rows' runs and values
  // into its own buffer; the caller then concatenates them in row order.
  sc.row_ranges.resize(static_cast<size_t>(rows));
  sc.block_values.resize(static_cast<size_t>(blocks));
  pool_->run(blocks, [&](int64_t task) {
    std::vector<double> xs;
    xs.reserve(64);
    std::vector<float>& values = sc.block_values[static_cast<size_t>(task)];
    values.clear();
    const int64_t end = std::min(rows, (task + 1) * per);
    for (int64_t r = task * per; r < end; ++r) {
      std::vector<Range>& ranges = sc.row_ranges[static_cast<size_t>(r)];
      row_ranges(r, ranges, xs);
      for (const Range& range : ranges) {
        const size_t at = values.size();
        values.resize(at + static_cast<size_t>(range[1] - range[0]));
        fill_cells(r, range[0], range[1], values.data() + at);
      }
    }
  });
  size_t total = 0;
  for (const std::vector<float>& values : sc.block_values) total += values.size();
  sparse->values.resize(total);
  total = 0;
  for (int64_t r = 0; r < rows; ++r)
    for (const Range& range : sc.row_ranges[static_cast<size_t>(r)]) {
      sparse->runs.push_back({region.min_y + r, region.min_x + range[0], region.min_x + range[1], total});
      total += static_cast<size_t>(range[1] - range[0]);
    }
  float* out = sparse->values.data();
  for (const std::vector<float>& values : sc.block_values) out = std::copy(values.begin(), values.end(), out);
  return OkStatus();
}

}  // namespace tessera
