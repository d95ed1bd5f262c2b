#include "fusion/cpu/BeamCopy.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace tessera::cpu {
namespace {

constexpr int kCopyBeamsPerTask = 32, kPrefetchBeamsAhead = 4, kMaxPrefetchCells = 512;

}  // namespace

int64_t BeamCopy::prepare(const BeamTables& beams, const CellScale& scale, int copy_limit, int radial_cells) {
  const int count = beams.count;
  copy_limit_ = copy_limit;
  wide_box_ = scale.wideBox();
  beam.resize(count);
  offset.resize(count + 1);
  offset[0] = 0;
  for (int j = 0; j < count; ++j)
    offset[j + 1] = offset[j] + static_cast<size_t>(std::max(std::min(beams.cells[j], copy_limit), 1));
  const size_t total_cells = offset[count];
  const size_t stride_now = static_cast<size_t>(std::max(radial_cells, 1)) + 3;
  if (stride_now != beam_stride || padded_values.size() != stride_now * static_cast<size_t>(count)) {
    beam_stride = stride_now;
    padded_values.assign(beam_stride * static_cast<size_t>(count), 0.0f);
    dirty_.assign(count, 0);
  }
  if (wide_box_) prefix_values.resize(total_cells + static_cast<size_t>(count));
  const int longest = *std::max_element(beams.cells.begin(), beams.cells.end());
  near_cells = std::max(
      1, std::min(static_cast<int>(std::min(std::ceil((scale.rho1 - scale.r0) * scale.inv_dr + scale.hu), 1e9)) + 2,
                  longest + 2));
  stride = static_cast<size_t>(near_cells) + 1;
  sat.resize(static_cast<size_t>(count + 1) * stride);
  return (count + kCopyBeamsPerTask - 1) / kCopyBeamsPerTask;
}

void BeamCopy::copyBeams(const PolarModel& model, const BeamTables& beams, int64_t task) {
  const int end = std::min<int>(beams.count, static_cast<int>(task + 1) * kCopyBeamsPerTask);
  for (int j = static_cast<int>(task) * kCopyBeamsPerTask; j < end; ++j) {
    // Beams lie a model row apart (kilobytes for a long-range scanner), a page or more,
    // which the hardware prefetcher does not cross: ask for a beam a few ahead.
    if (const int ahead = j + kPrefetchBeamsAhead; ahead < end) {
      const char* next = reinterpret_cast<const char*>(model.beam(beams.model_beam(ahead)));
      const int bytes = std::min(std::min(beams.cells[ahead], copy_limit_), kMaxPrefetchCells) * 4;
      for (int at = 0; at < bytes; at += 64) __builtin_prefetch(next + at);
    }
    const float* v = model.beam(beams.model_beam(j));
    float* q = padded_values.data() + static_cast<size_t>(j) * beam_stride;
    const int n = std::min(beams.cells[j], copy_limit_), m = std::max(n, 1);  // an empty beam is one cell of 0
    q[0] = 0.0f;
    std::copy(v, v + n, q + 1);
    // Past the cells: zeros (the last scan's longer copy cleared).
    if (dirty_[j] > n + 1) std::fill(q + n + 1, q + dirty_[j], 0.0f);
    dirty_[j] = n + 1;
    const double* prefix = nullptr;
    if (wide_box_) {
      double* p = prefix_values.data() + offset[j] + static_cast<size_t>(j);
      p[0] = 0.0;
      double acc = 0.0;
      for (int k = 0; k < n; ++k) p[k + 1] = (acc += v[k]);
      if (n == 0) p[1] = 0.0;
      prefix = p;
    }
    beam[j] = {beams.lo_edge()[j], beams.hi_edge()[j], prefix, q, m};
    // Column j + 1 of the table: beam j's cumulative sum over its first min(k, m) cells.
    double* column = sat.data() + (j + 1) * stride;
    double acc = 0.0;
    for (int k = 0; k <= near_cells; ++k) {
      column[k] = acc;
      if (k < m) acc += q[k + 1];
    }
  }
}

bool BeamCopy::indexable32() const {
  // Gathers address up to two past an index (a cell and the next one).
  constexpr size_t kLimit = static_cast<size_t>(INT32_MAX) - 4;
  return padded_values.size() < kLimit && sat.size() < kLimit;
}

void BeamCopy::sumColumns(int count) {
  std::fill(sat.begin(), sat.begin() + static_cast<std::ptrdiff_t>(stride), 0.0);
  for (int j = 1; j <= count; ++j) {
    const double* before = sat.data() + (j - 1) * stride;
    double* column = sat.data() + j * stride;
    for (size_t k = 0; k < stride; ++k) column[k] += before[k];
  }
}

}  // namespace tessera::cpu
