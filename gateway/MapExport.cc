#include "gateway/MapExport.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>

#include "core/LogOdds.h"
#include "core/IntegerDivision.h"

namespace tessera {

namespace {


// Rows are read in strips so only the output, not a float copy of it, is held.
constexpr int64_t kStripRows = 64;

// Calls row_out(row index from the north, values west to east) for every row.
Status ForEachRow(const MapSource& source, const MapRaster& r,
                  const std::function<void(int64_t, const float*)>& row_out) {
  if (r.blocks.empty()) {  // the empty map: one unknown pixel
    const float nan = std::nanf("");
    row_out(0, &nan);
    return OkStatus();
  }
  std::vector<float> strip;
  for (int64_t top = 0; top < r.height; top += kStripRows) {
    const int64_t rows = std::min(kStripRows, r.height - top);
    // Image rows [top, top + rows) are block rows max_y - top - rows .. max_y - top.
    const CellBounds b{r.blocks.min_x, r.blocks.max_y - top - rows, r.blocks.max_x, r.blocks.max_y - top};
    strip.resize(static_cast<size_t>(rows * r.width));
    if (Status s = source.readLevel(r.level, b, r.reduction, strip.data()); !s) return s;
    for (int64_t i = 0; i < rows; ++i) row_out(top + i, &strip[static_cast<size_t>((rows - 1 - i) * r.width)]);
  }
  return OkStatus();
}

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

}  // namespace

Status MapExportOptions::validate() const {
  if (level < 0 || level > 40) {
    return MakeError(ErrorKind::kInvalidArgument, "level " + std::to_string(level) + " outside [0, 40]");
  }
  if (max_cells < 1) return MakeError(ErrorKind::kInvalidArgument, "max_cells must be >= 1");
  return OkStatus();
}

Expected<MapRaster> PlanMapExport(const MapSource& source, const MapExportOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  MapRaster r;
  r.level = options.level;
  r.reduction = options.reduction;
  r.version = source.version();
  const CellBounds cells = source.bounds();
  const int64_t k = int64_t{1} << std::min(options.level, 62);
  r.resolution_m = source.cellSize() * std::ldexp(1.0, options.level);
  if (cells.empty()) {
    r.width = r.height = 1;
    return r;
  }
  r.blocks = {FloorDiv(cells.min_x, k), FloorDiv(cells.min_y, k), CeilDiv(cells.max_x, k), CeilDiv(cells.max_y, k)};
  r.width = r.blocks.max_x - r.blocks.min_x;
  r.height = r.blocks.max_y - r.blocks.min_y;
  const uint64_t n = static_cast<uint64_t>(r.width) * static_cast<uint64_t>(r.height);
  if (n > options.max_cells || r.width > (int64_t{1} << 31) - 1 || r.height > (int64_t{1} << 31) - 1) {
    return MakeError(ErrorKind::kOutOfRange,
                     "the map at level " + std::to_string(options.level) + " is " + std::to_string(r.width) + " x " +
                         std::to_string(r.height) + " = " + std::to_string(n) + " cells, above the export limit of " +
                         std::to_string(options.max_cells) + " cells; ask for a coarser ?level=");
  }
  r.origin_x_m = static_cast<double>(r.blocks.min_x) * r.resolution_m;
  r.origin_y_m = static_cast<double>(r.blocks.min_y) * r.resolution_m;
  return r;
}

uint8_t PgmPixelOf(float log_odds) {
  if (std::isnan(log_odds)) return kPgmUnknown;
  const double p = ProbabilityFromLogOdds(log_odds);
  if (p > kMapOccupiedThresh) return kPgmOccupied;
  if (p < kMapFreeThresh) return kPgmFree;
  return kPgmUnknown;
}

std::string MapYaml(const MapRaster& r, const std::string& image) {
  return "image: " + image + "\nmode: trinary\nresolution: " + Num(r.resolution_m) + "\norigin: [" +
         Num(r.origin_x_m) + ", " + Num(r.origin_y_m) + ", 0.0]\nnegate: 0\noccupied_thresh: " +
         Num(kMapOccupiedThresh) + "\nfree_thresh: " + Num(kMapFreeThresh) + "\n";
}

Expected<std::string> MapPgm(const MapSource& source, const MapRaster& r) {
  std::string header = "P5\n# tessera map: origin " + Num(r.origin_x_m) + " " + Num(r.origin_y_m) + " resolution " +
                       Num(r.resolution_m) + " version " + std::to_string(r.version) + "\n" +
                       std::to_string(r.width) + " " + std::to_string(r.height) + "\n255\n";
  std::string out;
  out.reserve(header.size() + static_cast<size_t>(r.width * r.height));
  out += header;
  const size_t base = out.size();
  out.resize(base + static_cast<size_t>(r.width * r.height));
  Status s = ForEachRow(source, r, [&](int64_t row, const float* v) {
    char* dst = &out[base + static_cast<size_t>(row * r.width)];
    for (int64_t x = 0; x < r.width; ++x) dst[x] = static_cast<char>(PgmPixelOf(v[x]));
  });
  if (!s) return s.error();
  return out;
}

Expected<std::vector<uint8_t>> MapPng(const MapSource& source, const MapRaster& r, const TileRenderOptions& options) {
  std::vector<uint8_t> indices(static_cast<size_t>(r.width * r.height));
  Status s = ForEachRow(source, r, [&](int64_t row, const float* v) {
    std::transform(v, v + r.width, &indices[static_cast<size_t>(row * r.width)], PaletteIndexOf);
  });
  if (!s) return s.error();
  return EncodePalettePng(indices, static_cast<int>(r.width), static_cast<int>(r.height), options);
}

}  // namespace tessera
