#pragma once
// The pyramid as /api/status and the WebSocket messages name it: max_zoom, tile_px,
// cell_m, origin_m (the top-left corner [x, y] in metres), size_m (the square's side).
#include <nlohmann/json.hpp>

#include "gateway/TilePyramid.h"

namespace tessera::http {

nlohmann::json PyramidJson(const TilePyramid& p, double cell_m);

}  // namespace tessera::http
