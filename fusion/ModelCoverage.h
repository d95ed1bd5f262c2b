#pragma once
// The triangles that hold every cell a polar model can change, for drawing it on a GPU
// (GlWarp's batches): the star-shaped region of its beams out to each beam's own extent,
// not its bounding box, so that a rasterizer shades the cells the model informs and
// few others (a room's scan whose longest beam runs down a corridor spans a box many
// times its area).
//
// Conservative for the box filter (fusion/gl/GlWarpShaders.h, BoxSum): a cell centre at
// (rho, theta) from the sensor can take a non-zero value from beam j only when
// |theta - theta_j| < hw + h / rho and rho < R_j + h (hw: half the beam's angular
// footprint, h: half a cell, R_j: the end of the beam's extent); every such centre lies
// inside the triangles (margins for float rounding included). Built from angular bins
// of the full turn and radial bands doubling from 4 cells out: a bin of a band is drawn
// when a beam whose footprint, widened by the band's largest h / rho, meets the bin
// reaches into the band. Edges are shared vertex for vertex (no T-junctions), so a
// rasterizer shades each cell centre inside at most once.
#include <cstdint>
#include <vector>

#include "core/PolarModel.h"
#include "core/Pose2.h"

namespace tessera {

// Appends the triangles (three (x, y) vertices each, six floats) for `model` at
// T_world_sensor, in the pixel coordinates of a target whose cell (0, 0) is world cell
// (min_x, min_y) at cell_m: world (X, Y) is (X / cell_m - min_x, Y / cell_m - min_y), a
// cell's centre is its index + 0.5. Nothing for a model without informative cells.
// Returns the number of vertices appended.
int64_t AppendModelCoverage(const PolarModel& model, const Pose2& T_world_sensor, int64_t min_x, int64_t min_y,
                            double cell_m, std::vector<float>& xy);

}  // namespace tessera
