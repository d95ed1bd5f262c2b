#include "core/PolarModel.h"

#include <algorithm>
#include <cmath>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/Check.h"

namespace tessera {

Status BeamGeometry::validate() const {
  if (beam_count <= 0 || beam_count > 65535)
    return MakeError(ErrorKind::kInvalidArgument, "beam_count must be in 1..65535, got " + std::to_string(beam_count));
  if (!std::isfinite(first_angle_rad) || !std::isfinite(angle_increment_rad) || !std::isfinite(beam_aperture_rad))
    return MakeError(ErrorKind::kInvalidArgument, "beam angles must be finite");
  if (beam_count > 1 && !(std::abs(angle_increment_rad) > 1e-9))
    return MakeError(ErrorKind::kInvalidArgument, "angle_increment_rad must be non-zero for several beams");
  if (std::abs(angle_increment_rad) * (beam_count - 1) > 2.0 * M_PI + 1e-6)
    return MakeError(ErrorKind::kInvalidArgument, "beams span more than a full turn");
  if (!(beam_aperture_rad > 0.0) || beam_aperture_rad > M_PI)
    return MakeError(ErrorKind::kInvalidArgument, "beam_aperture_rad must be in ]0, pi]");
  return OkStatus();
}

Status RadialGeometry::validate() const {
  if (!std::isfinite(first_range_m) || first_range_m < 0.0)
    return MakeError(ErrorKind::kInvalidArgument, "first_range_m must be finite and >= 0");
  if (!std::isfinite(cell_m) || !(cell_m >= 1e-3) || cell_m > 10.0)
    return MakeError(ErrorKind::kInvalidArgument, "radial cell_m must be in [0.001, 10] m");
  if (cell_count <= 0 || cell_count > 65535)
    return MakeError(ErrorKind::kInvalidArgument, "cell_count must be in 1..65535, got " + std::to_string(cell_count));
  return OkStatus();
}

Status ValidateModelSize(const BeamGeometry& beams, const RadialGeometry& radial) {
  if (auto s = beams.validate(); !s) return s;
  if (auto s = radial.validate(); !s) return s;
  if (static_cast<uint64_t>(beams.beam_count) * static_cast<uint64_t>(radial.cell_count) > kMaxPolarModelCells)
    return MakeError(ErrorKind::kOutOfRange, std::to_string(beams.beam_count) + " beams x " +
                                                 std::to_string(radial.cell_count) + " cells exceeds the " +
                                                 std::to_string(kMaxPolarModelCells) + " cells a model may have");
  return OkStatus();
}

int CountInformativeCells(const float* v, int n) {
#if defined(__SSE2__)
  const __m128 magnitude = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
  while (n >= 16) {
    const float* q = v + n - 16;
    const __m128 any = _mm_or_ps(_mm_or_ps(_mm_loadu_ps(q), _mm_loadu_ps(q + 4)),
                                 _mm_or_ps(_mm_loadu_ps(q + 8), _mm_loadu_ps(q + 12)));
    if (_mm_movemask_epi8(_mm_cmpeq_epi32(_mm_castps_si128(_mm_and_ps(any, magnitude)), _mm_setzero_si128())) != 0xffff)
      break;
    n -= 16;
  }
#endif
  while (n > 0 && v[n - 1] == 0.0f) --n;
  return n;
}

PolarModel::PolarModel(BeamGeometry beams, RadialGeometry radial)
    : beams_(beams), radial_(radial) {
  TESSERA_CHECK(beams_.beam_count > 0 && radial_.cell_count > 0);
  values_.assign(static_cast<size_t>(beams_.beam_count) * static_cast<size_t>(radial_.cell_count), 0.0f);
  extents_.resize(static_cast<size_t>(beams_.beam_count));
}

int PolarModel::extent(int b) const {
  std::atomic<int>& cached = extents_[static_cast<size_t>(b)].cells;
  int n = cached.load(std::memory_order_relaxed);
  if (n == CachedExtent::kUnknown) {
    n = CountInformativeCells(beam(b), radial_.cell_count);
    cached.store(n, std::memory_order_relaxed);
  }
  return n;
}

void PolarModel::setWrittenExtent(int b, int written) {
  TESSERA_CHECK(b >= 0 && b < beams_.beam_count && written >= 0 && written <= radial_.cell_count);
  extents_[static_cast<size_t>(b)].cells.store(CountInformativeCells(values_.data() + index(b, 0), written),
                                               std::memory_order_relaxed);
}

bool PolarModel::extentsCached() const {
  for (const CachedExtent& e : extents_)
    if (e.cells.load(std::memory_order_relaxed) == CachedExtent::kUnknown) return false;
  return true;
}

double PolarModel::informativeRange() const {
  int best = 0;
  for (int b = 0; b < beams_.beam_count; ++b) best = std::max(best, extent(b));
  return best == 0 ? 0.0 : radial_.first_range_m + best * radial_.cell_m;
}

}  // namespace tessera
