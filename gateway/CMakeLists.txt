# Tile pyramid and rendering (pure + libpng), and the HTTP adapter (Boost.Beast on Asio).
# The gateway's world map over the wavelet tree (tessera/map_update deltas, MapSource)
# and its atomic persistence (docs/persistence.md): pure, no DDS.
add_library(tessera_worldmap
  WorldMap.cc
  BlockMaxPyramid.cc
  MapStore.cc
)
target_link_libraries(tessera_worldmap PUBLIC tessera_wavelet nlohmann_json::nlohmann_json ZLIB::ZLIB)

# The gateway's inputs (map_update, grid, fusion_status samples as the generated
# types) decoded, counted and applied to the world map: no DataReader, so the
# bad-input matrix runs it without DDS.
add_library(tessera_mapfeed MapFeed.cc VehicleGroups.cc)
target_link_libraries(tessera_mapfeed PUBLIC tessera_worldmap tessera_dds)

add_library(tessera_tiles
  MapExport.cc
  TarArchive.cc
  TileCache.cc
  TilePath.cc
  TilePyramid.cc
  TileRenderer.cc
  WorldGridMapSource.cc
)
target_link_libraries(tessera_tiles PUBLIC tessera_core PNG::PNG nlohmann_json::nlohmann_json)

# The map as ROS 2 messages and the Foxglove WebSocket protocol's messages (pure;
# the CDR from the generated types of idl/Ros2OccupancyGrid.idl).
add_library(tessera_foxglove
  foxglove/FoxgloveProtocol.cc
  foxglove/OccupancyGridMessages.cc
  foxglove/Ros2MapSchemas.cc
  foxglove/TfMessages.cc
)
target_link_libraries(tessera_foxglove PUBLIC tessera_tiles tessera_idl nlohmann_json::nlohmann_json)

# The viewer page (gateway/web/, docs/viewer.md): Leaflet from npm inlined at build
# time, embedded as a byte array in the generated ${TESSERA_VIEWER_CC}.
include(web/viewer.cmake)

add_library(tessera_http
  HttpServer.cc
  Metrics.cc
  http/BearerAuth.cc
  http/ChangePoller.cc
  http/EarlyRefusal.cc
  http/ExportEndpoint.cc
  http/FoxgloveFeed.cc
  http/FoxgloveSession.cc
  http/HttpSession.cc
  http/Listener.cc
  http/MapSync.cc
  http/MetricsEndpoint.cc
  http/PyramidJson.cc
  http/RequestCounters.cc
  http/Response.cc
  http/Router.cc
  http/StatusEndpoint.cc
  http/TileEndpoint.cc
  http/ViewerEndpoint.cc
  http/WebSocketFeed.cc
  http/WebSocketSession.cc
  "${TESSERA_VIEWER_CC}"
)
# Beast and Asio are header-only (Boost.System too, since 1.69); Threads for Asio.
target_link_libraries(tessera_http PUBLIC tessera_tiles tessera_foxglove Boost::headers Threads::Threads nlohmann_json::nlohmann_json)

# Load benchmark server (deploy/bench/tiles_wrk.sh, docs/gateway.md): the HTTP server
# over the world map that `tessera gateway` serves, fed through MapFeed.
add_executable(tessera_tile_bench bench/TileServerBench.cc)
target_link_libraries(tessera_tile_bench PRIVATE tessera_http tessera_mapfeed)
