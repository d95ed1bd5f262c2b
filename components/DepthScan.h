#pragma once
// A depth image (Kinect v1, TUM RGB-D, NYU raw) becomes one planar LaserScan
// (docs/models.md §5, paper 002 §4.1.1): the pixels of one image row, or the nearest of
// a band of rows, each column seen along its exact pinhole ray.
//
// Sensor frame of the scan: x forward along the optical axis, y to the left. The
// image's u grows to the right, so column u looks at θ_u = atan((cx − u)/fx): angles
// decrease with u. Depth is the z coordinate of a point, not its ray length; the
// planar range of column u is r = z / cos θ_u (the point's distance in the sensor's
// x-y plane, whatever its row: the vertical offset is dropped by the projection).
//
// Non-uniform angles. Pinhole columns are not equally spaced in angle (TUM fr1:
// 1.93 mrad per column at the centre, 1.40 mrad at the edges), but BeamGeometry has
// one increment. A best-fit uniform increment would put a column up to 0.67° (11.7
// mrad, 7 cm at 6 m) off its true ray. Instead the scan is resampled: as many beams
// as used columns, spread uniformly over the same angular span (outermost column
// centre to outermost column centre); every column feeds the beam nearest to it in
// angle, a beam fed by several columns takes their nearest range (the conservative
// choice for obstacles), and a beam fed by none (at the centre, where columns are
// wider than a beam) takes its nearest column. No column is dropped, no depth is
// interpolated across an edge (no phantom mixed-pixel points), and each range sits
// within about half a column (~1 mrad, 6 mm at 6 m) of its true angle; the exact
// worst case is DepthScanner::maxAngleErrorRad().
#include <cstdint>
#include <vector>

#include "components/LaserScan.h"
#include "core/Expected.h"

namespace tessera {

// Row-major depth in metres: depth_m[v * width + u]. A value that is NaN, infinite,
// zero or negative means "no data" (TUM and NYU both use 0).
struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> depth_m;

  float at(int u, int v) const { return depth_m[static_cast<size_t>(v) * static_cast<size_t>(width) + static_cast<size_t>(u)]; }
  // Dimensions positive and matching the buffer.
  Status validate() const;
};

// Pinhole intrinsics of the depth image, pixels; pixel u's centre is at coordinate u.
struct PinholeIntrinsics {
  double fx_px = 0.0;
  double fy_px = 0.0;
  double cx_px = 0.0;
  double cy_px = 0.0;
  Status validate() const;
};

struct DepthScanOptions {
  enum class RowSelection {
    kPrincipalRow,   // the row through the principal point (round(cy)): rays in the optical-axis plane
    kNearestInBand,  // the nearest valid range over rows principal ± band_half_height_px
  };
  RowSelection rows = RowSelection::kPrincipalRow;
  int band_half_height_px = 0;  // rows around the principal row for kNearestInBand (must be 0 otherwise)
  int null_band_right_px = 8;   // Kinect: no data in the rightmost 8 columns; these columns get no beam
  double min_range_m = 0.5;     // planar ranges below are dropped (Kinect: no reliable data under 0.5 m)
  double max_range_m = 6.0;     // planar ranges at or beyond are "no return" (usable range 4-6 m)
  Status validate() const;
};

// Per-scan counters. Pixel counts are over the selected rows of the used columns.
struct DepthScanStats {
  int beams = 0;
  int beams_hit = 0;             // a range in [min, max[
  int beams_no_return = 0;       // only ranges at or beyond max: +inf
  int beams_no_data = 0;         // no usable pixel at all: NaN (invalid)
  int columns_null_band = 0;     // columns dropped as the sensor's null band
  int64_t pixels_no_data = 0;    // NaN, infinite, zero or negative depth
  int64_t pixels_below_min = 0;  // planar range below min_range_m (dropped)
  int64_t pixels_beyond_max = 0; // planar range at or beyond max_range_m
};

// The column → beam resampling for one camera, image size and options; built once
// and reused for every frame.
class DepthScanner {
 public:
  static Expected<DepthScanner> Create(int width, int height, const PinholeIntrinsics& intrinsics,
                                       const DepthScanOptions& options);

  const BeamGeometry& geometry() const { return geometry_; }
  const DepthScanOptions& options() const { return options_; }
  int width() const { return width_; }
  int height() const { return height_; }
  int principalRow() const { return principal_row_; }
  int firstRow() const { return first_row_; }  // selected rows: [firstRow, lastRow]
  int lastRow() const { return last_row_; }
  // Exact pinhole angle of column u (sensor frame, radians).
  double columnAngle(int u) const { return column_angle_[static_cast<size_t>(u)]; }
  // Columns feeding beam b: [first, last], inclusive, first <= last.
  int firstColumnOf(int beam) const { return beam_first_col_[static_cast<size_t>(beam)]; }
  int lastColumnOf(int beam) const { return beam_last_col_[static_cast<size_t>(beam)]; }
  // Largest |θ_u − θ_b| over every beam b and column u feeding it.
  double maxAngleErrorRad() const { return max_angle_error_rad_; }

  // One scan from a frame of this scanner's size (kInconsistent otherwise). Ranges:
  // the nearest planar range in [min, max[ of the beam's pixels; +inf when its only
  // valid pixels are at or beyond max (no return); NaN when it has none (invalid).
  // stamp_s and the poses are left for the caller.
  Expected<LaserScan> scan(const DepthImage& image, DepthScanStats* stats = nullptr) const;

 private:
  DepthScanner() = default;
  int width_ = 0, height_ = 0;
  int principal_row_ = 0, first_row_ = 0, last_row_ = 0;
  DepthScanOptions options_;
  BeamGeometry geometry_;
  std::vector<double> column_angle_;  // per image column
  std::vector<double> inv_cos_;       // 1 / cos θ_u per column
  std::vector<int> beam_first_col_, beam_last_col_;
  double max_angle_error_rad_ = 0.0;
};

// Convenience for a single frame: Create + scan.
Expected<LaserScan> DepthImageToScan(const DepthImage& image, const PinholeIntrinsics& intrinsics,
                                     const DepthScanOptions& options, DepthScanStats* stats = nullptr);

}  // namespace tessera
