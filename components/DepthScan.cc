#include "components/DepthScan.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/Check.h"

namespace tessera {

namespace {
// Larger than any depth camera this code knows (Kinect v1/v2, RealSense, TUM, NYU)
// by 10x; it bounds allocations from a corrupt header.
constexpr int kMaxImageSidePx = 16384;
}  // namespace

Status DepthImage::validate() const {
  if (width <= 0 || height <= 0 || width > kMaxImageSidePx || height > kMaxImageSidePx)
    return MakeError(ErrorKind::kInvalidArgument, "depth image must be 1.." + std::to_string(kMaxImageSidePx) +
                                                      " pixels on a side, got " + std::to_string(width) + "x" +
                                                      std::to_string(height));
  if (depth_m.size() != static_cast<size_t>(width) * static_cast<size_t>(height))
    return MakeError(ErrorKind::kInconsistent, "depth image " + std::to_string(width) + "x" + std::to_string(height) +
                                                   " holds " + std::to_string(depth_m.size()) + " values");
  return OkStatus();
}

Status PinholeIntrinsics::validate() const {
  if (!(std::isfinite(fx_px) && fx_px > 0.0 && std::isfinite(fy_px) && fy_px > 0.0))
    return MakeError(ErrorKind::kInvalidArgument, "focal lengths fx_px, fy_px must be finite and > 0");
  if (!(std::isfinite(cx_px) && std::isfinite(cy_px)))
    return MakeError(ErrorKind::kInvalidArgument, "principal point cx_px, cy_px must be finite");
  return OkStatus();
}

Status DepthScanOptions::validate() const {
  if (rows != RowSelection::kPrincipalRow && rows != RowSelection::kNearestInBand)
    return MakeError(ErrorKind::kInvalidArgument, "unknown row selection");
  if (band_half_height_px < 0 || band_half_height_px > kMaxImageSidePx)
    return MakeError(ErrorKind::kInvalidArgument, "band_half_height_px must be >= 0");
  if (rows == RowSelection::kPrincipalRow && band_half_height_px != 0)
    return MakeError(ErrorKind::kInvalidArgument,
                     "band_half_height_px applies to the nearest-in-band row selection only (principal row: 0)");
  if (null_band_right_px < 0 || null_band_right_px > kMaxImageSidePx)
    return MakeError(ErrorKind::kInvalidArgument, "null_band_right_px must be >= 0");
  if (!(std::isfinite(min_range_m) && min_range_m >= 0.0))
    return MakeError(ErrorKind::kInvalidArgument, "min_range_m must be finite and >= 0");
  if (!(std::isfinite(max_range_m) && max_range_m > min_range_m && max_range_m < 1e4))
    return MakeError(ErrorKind::kInvalidArgument, "max_range_m must be finite, above min_range_m and below 10 km");
  return OkStatus();
}

Expected<DepthScanner> DepthScanner::Create(int width, int height, const PinholeIntrinsics& intrinsics,
                                            const DepthScanOptions& options) {
  if (auto s = options.validate(); !s) return s.error();
  if (auto s = intrinsics.validate(); !s) return s.error();
  if (width <= 0 || height <= 0 || width > kMaxImageSidePx || height > kMaxImageSidePx)
    return MakeError(ErrorKind::kInvalidArgument, "image size must be 1.." + std::to_string(kMaxImageSidePx) +
                                                      " pixels on a side");
  const int n = width - options.null_band_right_px;  // used columns 0..n-1
  if (n < 2)
    return MakeError(ErrorKind::kInvalidArgument, "null band of " + std::to_string(options.null_band_right_px) +
                                                      " columns leaves fewer than 2 columns of a " +
                                                      std::to_string(width) + "-wide image");
  DepthScanner s;
  s.width_ = width;
  s.height_ = height;
  s.options_ = options;
  s.principal_row_ = static_cast<int>(std::clamp(std::lround(intrinsics.cy_px), 0L, static_cast<long>(height - 1)));
  const int half = options.rows == DepthScanOptions::RowSelection::kNearestInBand ? options.band_half_height_px : 0;
  s.first_row_ = std::max(0, s.principal_row_ - half);
  s.last_row_ = std::min(height - 1, s.principal_row_ + half);

  s.column_angle_.resize(static_cast<size_t>(width));
  s.inv_cos_.resize(static_cast<size_t>(width));
  for (int u = 0; u < width; ++u) {
    const double t = (intrinsics.cx_px - u) / intrinsics.fx_px;
    s.column_angle_[static_cast<size_t>(u)] = std::atan(t);
    s.inv_cos_[static_cast<size_t>(u)] = std::sqrt(1.0 + t * t);  // 1/cos(atan t), exact form
  }
  // Beams in increasing angle: beam 0 at the last used column (rightmost), beam n-1 at column 0.
  const double first = s.column_angle_[static_cast<size_t>(n - 1)];
  const double last = s.column_angle_[0];
  const double step = (last - first) / (n - 1);
  s.geometry_.first_angle_rad = first;
  s.geometry_.angle_increment_rad = step;
  s.geometry_.beam_count = n;
  s.geometry_.beam_aperture_rad = step;
  if (auto st = s.geometry_.validate(); !st) return st.error();

  s.beam_first_col_.assign(static_cast<size_t>(n), std::numeric_limits<int>::max());
  s.beam_last_col_.assign(static_cast<size_t>(n), -1);
  for (int u = 0; u < n; ++u) {
    const double pos = (s.column_angle_[static_cast<size_t>(u)] - first) / step;
    const int b = static_cast<int>(std::clamp(std::lround(pos), 0L, static_cast<long>(n - 1)));
    s.beam_first_col_[static_cast<size_t>(b)] = std::min(s.beam_first_col_[static_cast<size_t>(b)], u);
    s.beam_last_col_[static_cast<size_t>(b)] = std::max(s.beam_last_col_[static_cast<size_t>(b)], u);
  }
  for (int b = 0; b < n; ++b) {
    const double theta = s.geometry_.angleOf(b);
    if (s.beam_last_col_[static_cast<size_t>(b)] < 0) {
      // No column centre in this beam's sector: the nearest column in angle feeds it.
      const double u_cont = intrinsics.cx_px - intrinsics.fx_px * std::tan(theta);
      const int lo = static_cast<int>(std::clamp(std::floor(u_cont), 0.0, double(n - 1)));
      const int hi = std::min(lo + 1, n - 1);
      const int u = std::abs(s.column_angle_[static_cast<size_t>(lo)] - theta) <=
                            std::abs(s.column_angle_[static_cast<size_t>(hi)] - theta)
                        ? lo
                        : hi;
      s.beam_first_col_[static_cast<size_t>(b)] = s.beam_last_col_[static_cast<size_t>(b)] = u;
    }
    for (int u = s.beam_first_col_[static_cast<size_t>(b)]; u <= s.beam_last_col_[static_cast<size_t>(b)]; ++u)
      s.max_angle_error_rad_ = std::max(s.max_angle_error_rad_, std::abs(s.column_angle_[static_cast<size_t>(u)] - theta));
  }
  return s;
}

Expected<LaserScan> DepthScanner::scan(const DepthImage& image, DepthScanStats* stats) const {
  if (auto s = image.validate(); !s) return s.error();
  if (image.width != width_ || image.height != height_)
    return MakeError(ErrorKind::kInconsistent, "depth image is " + std::to_string(image.width) + "x" +
                                                   std::to_string(image.height) + ", the scanner was built for " +
                                                   std::to_string(width_) + "x" + std::to_string(height_));
  const int n = geometry_.beam_count;
  const float kInf = std::numeric_limits<float>::infinity();
  const float kNaN = std::numeric_limits<float>::quiet_NaN();
  DepthScanStats st;
  st.beams = n;
  st.columns_null_band = width_ - n;

  // Per used column: nearest range in [min, max[ (+inf if none) and whether any pixel was beyond max.
  std::vector<float> col_nearest(static_cast<size_t>(n), kInf);
  std::vector<uint8_t> col_beyond(static_cast<size_t>(n), 0);
  for (int v = first_row_; v <= last_row_; ++v) {
    const float* row = image.depth_m.data() + static_cast<size_t>(v) * static_cast<size_t>(width_);
    for (int u = 0; u < n; ++u) {
      const float z = row[u];
      if (!(std::isfinite(z) && z > 0.0f)) {
        ++st.pixels_no_data;
        continue;
      }
      // Classified as stored (float), so a range just under max cannot round onto max later.
      const float r = static_cast<float>(z * inv_cos_[static_cast<size_t>(u)]);
      if (r < options_.min_range_m) {
        ++st.pixels_below_min;
      } else if (r >= options_.max_range_m) {
        ++st.pixels_beyond_max;
        col_beyond[static_cast<size_t>(u)] = 1;
      } else {
        col_nearest[static_cast<size_t>(u)] = std::min(col_nearest[static_cast<size_t>(u)], r);
      }
    }
  }

  LaserScan out;
  out.geometry = geometry_;
  out.min_range_m = options_.min_range_m;
  out.max_range_m = options_.max_range_m;
  out.ranges_m.resize(static_cast<size_t>(n));
  for (int b = 0; b < n; ++b) {
    float nearest = kInf;
    bool beyond = false;
    for (int u = firstColumnOf(b); u <= lastColumnOf(b); ++u) {
      nearest = std::min(nearest, col_nearest[static_cast<size_t>(u)]);
      beyond = beyond || col_beyond[static_cast<size_t>(u)] != 0;
    }
    float& r = out.ranges_m[static_cast<size_t>(b)];
    if (nearest < kInf) {
      r = nearest;
      ++st.beams_hit;
    } else if (beyond) {
      r = kInf;
      ++st.beams_no_return;
    } else {
      r = kNaN;
      ++st.beams_no_data;
    }
  }
  TESSERA_CHECK(st.beams_hit + st.beams_no_return + st.beams_no_data == n);
  if (stats != nullptr) *stats = st;
  return out;
}

Expected<LaserScan> DepthImageToScan(const DepthImage& image, const PinholeIntrinsics& intrinsics,
                                     const DepthScanOptions& options, DepthScanStats* stats) {
  if (auto s = image.validate(); !s) return s.error();
  auto scanner = DepthScanner::Create(image.width, image.height, intrinsics, options);
  if (!scanner) return scanner.error();
  return scanner->scan(image, stats);
}

}  // namespace tessera
