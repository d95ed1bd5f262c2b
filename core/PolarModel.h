#pragma once
// The per-scan polar model that every sensor component produces and every warp
// backend consumes: for each beam, log p(z|occ)/p(z|emp) per radial cell.
// Radial cell i (0-based) covers radii ]first_range_m + i*cell_m, first_range_m + (i+1)*cell_m]
// (docs/models.md §2 numbers cells from 1: cell k covers ]k-1, k]). Beam b is centred at
// first_angle_rad + b*angle_increment_rad and covers beam_aperture_rad around it.
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "core/Expected.h"
#include "core/Pose2.h"

namespace tessera {

struct BeamGeometry {
  double first_angle_rad = 0.0;
  double angle_increment_rad = 0.0;
  int beam_count = 0;
  double beam_aperture_rad = 0.0;  // angular width of one beam's footprint

  double angleOf(int beam) const { return first_angle_rad + beam * angle_increment_rad; }
  Status validate() const;
};

struct RadialGeometry {
  double first_range_m = 0.0;
  double cell_m = 0.05;
  int cell_count = 0;

  double maxRange() const { return first_range_m + cell_m * cell_count; }
  Status validate() const;
};

// The most cells (beams x radial cells) one model may have: 64 MB dense. Each count
// may be 65535 alone, and together they would be a 17 GB model; a SICK scan to 81.9 m
// at 5 cm is 0.6 M cells. Every builder and decoder checks this before allocating.
inline constexpr uint64_t kMaxPolarModelCells = uint64_t{1} << 24;

// The geometries' own checks, and their product within kMaxPolarModelCells.
Status ValidateModelSize(const BeamGeometry& beams, const RadialGeometry& radial);

// Number of leading cells of v[0..n) up to and including the last non-zero one
// (-0 counts as 0), scanning back from the end sixteen cells at a time (SSE2).
int CountInformativeCells(const float* v, int n);

// Per-beam extents are cached: computed on the first extent(b) (or informativeRange())
// after beam b was last handed out for writing, then free. A dense model is mostly
// trailing zeros (361 x 1,639 floats for a SICK scan to 81.9 m, 2.4 MB), and every
// warp and footprint needs each beam's extent: without the cache each consumer
// rescanned them (0.2-0.3 ms per scan, a fifth of the cpu warp). The non-const
// accessors (at(), beam()) forget beam b's extent; so a pointer from beam(b) is for
// writing before the next extent query: to write again, call beam(b) again. The
// cache is safe to fill from several threads reading one const model at once.
class PolarModel {
 public:
  PolarModel() = default;
  // All values 0 (no information).
  PolarModel(BeamGeometry beams, RadialGeometry radial);

  const BeamGeometry& beams() const { return beams_; }
  const RadialGeometry& radial() const { return radial_; }
  float at(int beam, int cell) const { return values_[index(beam, cell)]; }
  float& at(int beam, int cell) {
    forgetExtent(beam);
    return values_[index(beam, cell)];
  }
  const float* beam(int b) const { return values_.data() + index(b, 0); }
  float* beam(int b) {
    forgetExtent(b);
    return values_.data() + index(b, 0);
  }
  // Cells at and beyond this index are 0 for beam b (used to bound work and wire size).
  // Cached (see above): O(1) after the first call.
  int extent(int b) const;
  // A producer's record that beam b's cells at and beyond `written` are 0 (it wrote
  // only below `written` into a beam that was all 0 there): the extent is then found
  // by scanning back from `written` instead of from the end, which for a hit at 5 m of
  // an 82 m beam skips 1,500 zeros. A wrong record gives a wrong extent, so producers
  // call it only where they know (DiracModel, the DDS decoder) and the tests of those
  // producers compare it with a full scan.
  void setWrittenExtent(int b, int written);
  // Whether every beam's extent is cached (extent() is then a load): lets a consumer
  // skip sharing the scan out over threads when there is nothing to scan.
  bool extentsCached() const;
  // Largest radius (m) carrying a non-zero value over all beams; 0 if none.
  double informativeRange() const;

 private:
  size_t index(int beam, int cell) const {
    return static_cast<size_t>(beam) * static_cast<size_t>(radial_.cell_count) + static_cast<size_t>(cell);
  }
  // An atomic that copies (a model is a value type); kUnknown until computed. Racing
  // computations store the same value, so relaxed order is enough.
  struct CachedExtent {
    static constexpr int kUnknown = -1;
    std::atomic<int> cells{kUnknown};
    CachedExtent() = default;
    CachedExtent(const CachedExtent& o) : cells(o.cells.load(std::memory_order_relaxed)) {}
    CachedExtent& operator=(const CachedExtent& o) {
      cells.store(o.cells.load(std::memory_order_relaxed), std::memory_order_relaxed);
      return *this;
    }
  };
  void forgetExtent(int b) { extents_[static_cast<size_t>(b)].cells.store(CachedExtent::kUnknown, std::memory_order_relaxed); }
  BeamGeometry beams_;
  RadialGeometry radial_;
  std::vector<float> values_;
  mutable std::vector<CachedExtent> extents_;  // per beam
};

// One model as it travels from a sensor to fusion, in pure form (the DDS adapter
// converts to and from the IDL type).
struct SensorModelSample {
  std::string sensor_id;
  uint64_t sequence = 0;
  int64_t stamp_ns = 0;
  Pose2 T_vehicle_sensor;
  Pose2 T_world_vehicle;
  PolarModel model;

  Pose2 T_world_sensor() const { return T_world_vehicle * T_vehicle_sensor; }
};

}  // namespace tessera
