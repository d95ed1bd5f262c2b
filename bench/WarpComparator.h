#pragma once
// An outside method that `bench warp` holds against Tessera's warp backends: it warps
// the same scans, fuses them into a persistent grid of its own, and gives back one
// scan's update over the grid for the errors against the exact overlay.
#include <memory>
#include <string>

#include "components/LaserScan.h"
#include "core/PolarModel.h"
#include "core/Pose2.h"
#include "core/WorldGrid.h"
#include "fusion/WarpBackend.h"

namespace tessera {

class WarpComparator {
 public:
  virtual ~WarpComparator() = default;
  // The row name in the report ("opencv-remap", "octomap").
  virtual std::string name() const = 0;
  // Untimed: what the method needs for this scan before its timed part.
  virtual void prepare(const LaserScan& scan, const PolarModel& model, const Pose2& T_world_sensor,
                       const CellBounds& grid, double cell_m) = 0;
  // Timed: the warp of the prepared scan and its fusion into the persistent grid.
  virtual void warpAndFuse(const PolarModel& model) = 0;
  // Untimed: this scan's update alone over the grid (0 where it says nothing).
  virtual const GridPatch& update() = 0;
  // A line for the report after the table (no newline).
  virtual std::string summary(int scans) const = 0;
};

}  // namespace tessera
