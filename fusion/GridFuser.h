#pragma once
// The fusion core: validated sensor models in, a clamped world-aligned log-odds
// grid out (MODELS.md §1: fusion across sensors and time is a sum of log-ratios).
// Pure: the DDS service feeds it samples and publishes what it marks dirty.
#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "core/PolarModel.h"
#include "core/WorldGrid.h"
#include "fusion/WarpBackend.h"

namespace tessera {

struct GridFuserOptions {
  double cell_m = 0.05;
  float clamp_log_odds = 7.0f;        // |L| limit so the map stays responsive (paper 002)
  double max_footprint_cells = 16e6;  // refuses models whose footprint would exceed this
  Status validate() const;
};

struct SensorCounters {
  uint64_t fused = 0;
  uint64_t rejected = 0;
  uint64_t out_of_order = 0;  // sequence not above the last fused one (dropped)
  uint64_t last_sequence = 0;
  int64_t last_stamp_ns = 0;
};

struct FuserCounters {
  uint64_t fused = 0;
  uint64_t rejected = 0;
  uint64_t cells_updated = 0;
};

class GridFuser {
 public:
  GridFuser(GridFuserOptions options, std::unique_ptr<WarpBackend> backend);

  // Warps and adds one model. A sample that is invalid, out of order for its
  // sensor, or would produce non-finite updates is rejected whole (the grid is
  // untouched) with an error saying why; counters say how many.
  Status fuse(const SensorModelSample& sample);

  WorldGrid& grid() { return grid_; }
  const WorldGrid& grid() const { return grid_; }
  const FuserCounters& counters() const { return counters_; }
  const std::map<std::string, SensorCounters>& sensors() const { return sensors_; }

 private:
  GridFuserOptions options_;
  std::unique_ptr<WarpBackend> backend_;
  WorldGrid grid_;
  GridPatch scratch_;
  FuserCounters counters_;
  std::map<std::string, SensorCounters> sensors_;
};

}  // namespace tessera
