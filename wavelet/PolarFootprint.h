#pragma once
// A polar model placed in the world, as the hierarchical rasterization
// (wavelet/WaveletRasterizer.h, paper 001's Algorithms 1 and 2) reads it: the model's
// value at a world point, and a conservative class for a whole box of points.
#include <vector>

#include "core/Expected.h"
#include "core/PolarModel.h"
#include "core/Pose2.h"
#include "core/WorldGrid.h"

namespace tessera {

// Point sampling: the update of a cell is the model's value at the cell's centre. A
// point at range rho and bearing phi (sensor frame) belongs to the beam whose centre
// angle is nearest (wrapping around), if it lies within that beam's aperture/2, and to
// radial cell i = ceil((rho - first_range_m) / cell_m) - 1 if 0 <= i < cell_count;
// anywhere else the update is 0.
//
// For the hierarchy every beam is read as piecewise constant: a leading run of cells
// that all hold the same value (for the Dirac model: the observed-empty span, l_emp),
// then arbitrary cells up to its extent (the hit cell, l_occ), then 0. Any PolarModel
// works; the Dirac shape is what makes the shortcuts pay.
enum class BlockKind {
  kZero,     // every sample point gets 0
  kUniform,  // every sample point gets `lo` (== hi), and lo != 0
  kBounded,  // every sample point gets a value in [lo, hi]: leading runs and 0 only, no hit
  kMixed,    // anything else (meets a hit zone, or cannot be told cheaply)
};

struct BlockClassification {
  BlockKind kind = BlockKind::kMixed;
  float lo = 0.0f;  // meaningful unless kMixed
  float hi = 0.0f;
};

class PolarFootprint {
 public:
  // The model must outlive the footprint (it is read, not copied). Errors
  // (kInvalidArgument): invalid geometry, non-finite pose, non-finite model values.
  static Expected<PolarFootprint> Create(const PolarModel& model, const Pose2& T_world_sensor);

  // The model's value at a world point (metres), by the point-sampling rule above.
  float valueAt(double x_m, double y_m) const;
  // Conservative class of every point of the box [x0, x1] x [y0, y1] (metres). A box
  // is never given a class its points do not all have; near boundaries it says kMixed.
  BlockClassification classify(double x0_m, double y0_m, double x1_m, double y1_m) const;
  // Cells whose centre can get a non-zero value (empty when the model is all zero).
  CellBounds cellBounds(double cell_m) const;

 private:
  struct Beam {
    int model_beam = 0;  // index in the model (beams are stored counter-clockwise here)
    float run_value = 0.0f;
    double run_end_m = 0.0;     // leading run covers radii ]first_range, run_end]
    double extent_end_m = 0.0;  // values beyond are 0; == first_range when the beam is empty
  };
  struct BeamRange {
    int lo = 0, hi = -1;
  };
  PolarFootprint() = default;
  int beamOf(double delta_rad) const;
  double relativeAngle(double x_m, double y_m) const;  // bearing relative to beam 0, in the window
  bool covered(double lo_rad, double hi_rad) const;

  const PolarModel* model_ = nullptr;
  double x_m_ = 0.0, y_m_ = 0.0, cos_ = 1.0, sin_ = 0.0;
  double first_angle_rad_ = 0.0;  // angle of beams_[0] in the sensor frame
  double increment_rad_ = 0.0;    // > 0
  double half_aperture_rad_ = 0.0;
  double window_lo_rad_ = 0.0;    // relative bearings are normalised into [lo, lo + 2 pi)
  double first_range_m_ = 0.0;
  double radial_cell_m_ = 0.0;
  double max_extent_end_m_ = 0.0;
  std::vector<Beam> beams_;
};

}  // namespace tessera
