#pragma once
// Where a polar model can touch the world grid, and how far each of its beams
// carries information. Shared by every warp backend and the fuser. Finding a beam's
// extent reads its trailing zeros (the only part of a warp that reads a whole dense
// model); PolarModel caches the result per beam, so only the first consumer of a
// model pays it.
#include <cstdint>

#include "core/PolarModel.h"
#include "core/Pose2.h"
#include "core/WorldGrid.h"

namespace tessera {

// Largest radius (m) carrying a non-zero value over all beams; 0 if none:
// PolarModel::informativeRange (cached per beam).
double InformativeRange(const PolarModel& model);

// World cells that a model seen from T_world_sensor can touch: the bounding box of
// its field-of-view sector up to the model's informative range, one cell of margin.
// Empty when the model carries no information.
CellBounds ModelFootprint(const PolarModel& model, const Pose2& T_world_sensor, double cell_m);
// The same for a known informative range (m), when the caller has it already.
CellBounds SectorFootprint(const BeamGeometry& beams, double informative_range_m, const Pose2& T_world_sensor,
                           double cell_m);


}  // namespace tessera
