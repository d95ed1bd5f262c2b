#include "gateway/http/PyramidJson.h"

namespace tessera::http {

nlohmann::json PyramidJson(const TilePyramid& p, double cell_m) {
  const MetreRect m = p.boundsM(cell_m);
  return {{"max_zoom", p.maxZoom()},
          {"tile_px", TilePyramid::kTilePx},
          {"cell_m", cell_m},
          {"origin_m", {m.min_x, m.max_y}},
          {"size_m", m.max_x - m.min_x}};
}

}  // namespace tessera::http
