#pragma once
// A fused log-odds grid kept where a backend computes (a GPU's memory), over one
// rectangular region of world cells: models are added to it and clamped there, and
// only the cells the caller asks for are copied to the host. The seam through which
// GridFuser keeps its active region on the GPU (GridResidence::kBackend) without
// knowing GL: fusion/GlWarp.h implements it.
//
// Values are log-odds with unknown as 0: a backend's grid cannot tell a cell never
// observed from one at exactly 0, so the host keeps that distinction (GridFuser).
#include <span>
#include <vector>

#include "core/Expected.h"
#include "core/PolarModel.h"
#include "core/Pose2.h"
#include "core/WorldGrid.h"

namespace tessera {

struct GridPatch;

// One model of a batch and where it was taken (the model must outlive the call).
struct PosedModel {
  const PolarModel* model = nullptr;
  Pose2 T_world_sensor;
};

class ResidentGrid {
 public:
  virtual ~ResidentGrid() = default;
  // Replaces the grid by initial.region with initial's values (finite; unknown as 0).
  // kOutOfRange when the backend cannot hold a region that large.
  virtual Status loadGrid(const GridPatch& initial) = 0;
  // Moves the grid to `region`, of the same size: the cells in both keep their values
  // (copied where the grid is, not through the host), the others are 0 for the caller
  // to write. kInvalidArgument before a loadGrid or for another size. Drops a pending read.
  virtual Status moveGrid(const CellBounds& region) = 0;
  // The region loaded last; empty before the first loadGrid.
  virtual CellBounds gridRegion() const = 0;
  // The limit every cell is clamped to after each model (|L| <= clamp).
  virtual float clampLogOdds() const = 0;
  // Adds the models in order, each clamped after it, as WorldGrid::addRuns would one
  // by one; cells outside the region are dropped. Returns per model the cells it may
  // have changed (empty when none). Every model is checked first: a refused batch
  // changes nothing.
  virtual Expected<std::vector<CellBounds>> addModels(std::span<const PosedModel> models) = 0;
  // Overwrites values.region (inside the grid) with values.values.
  virtual Status writeCells(const GridPatch& values) = 0;
  // Copies the regions (inside the grid) to the host, in order, after every model added so far.
  virtual Expected<std::vector<GridPatch>> readCells(std::span<const CellBounds> regions) = 0;
  // readCells() in two halves, so that the caller works (and the backend draws the next
  // models) while the copy runs: startReadCells() queues the copy of the regions as the
  // grid is now and returns; finishReadCells() waits for it and returns the values. One
  // read is pending at a time (kInvalidArgument otherwise); loadGrid drops a pending one.
  virtual Status startReadCells(std::span<const CellBounds> regions) = 0;
  virtual Expected<std::vector<GridPatch>> finishReadCells() = 0;
};

}  // namespace tessera
