# Tile pyramid and rendering (pure + libpng), and the HTTP adapter (civetweb).
# The wavelet world map (paper 001): pure.
add_library(tessera_wavelet
  WaveletMap.cc
)
target_link_libraries(tessera_wavelet PUBLIC tessera_core)

add_library(tessera_tiles
  TilePath.cc
  TilePyramid.cc
  TileRenderer.cc
)
target_link_libraries(tessera_tiles PUBLIC tessera_core PNG::PNG)

# The viewer page is embedded at build time so the binary serves it from anywhere:
# web/index.html becomes a byte array in a generated .cc, rebuilt when the page
# changes. The generator script is written here (build tree) so it lives in this file.
set(TESSERA_VIEWER_HTML "${CMAKE_CURRENT_SOURCE_DIR}/web/index.html")
set(TESSERA_VIEWER_CC "${CMAKE_CURRENT_BINARY_DIR}/ViewerHtml.cc")
set(TESSERA_EMBED_SCRIPT "${CMAKE_CURRENT_BINARY_DIR}/EmbedViewerHtml.cmake")
file(CONFIGURE OUTPUT "${TESSERA_EMBED_SCRIPT}" @ONLY CONTENT [==[
# Usage: cmake -DIN=<file> -DOUT=<file.cc> -P EmbedViewerHtml.cmake
file(READ "${IN}" hex HEX)
string(LENGTH "${hex}" hex_len)
math(EXPR size "${hex_len} / 2")
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
# One source line per line of the page keeps the generated file readable.
string(REPLACE "0x0a," "0x0a,\n" bytes "${bytes}")
file(WRITE "${OUT}" "// Generated from ${IN}; do not edit.\n#include <cstddef>\n\nnamespace tessera::detail {\nextern const unsigned char kViewerHtml[] = {\n${bytes}0x00};\nextern const std::size_t kViewerHtmlSize = ${size};\n}  // namespace tessera::detail\n")
]==])
add_custom_command(
  OUTPUT "${TESSERA_VIEWER_CC}"
  COMMAND "${CMAKE_COMMAND}" "-DIN=${TESSERA_VIEWER_HTML}" "-DOUT=${TESSERA_VIEWER_CC}" -P "${TESSERA_EMBED_SCRIPT}"
  DEPENDS "${TESSERA_VIEWER_HTML}" "${TESSERA_EMBED_SCRIPT}"
  COMMENT "Embedding the viewer page"
  VERBATIM)

add_library(tessera_http
  HttpServer.cc
  "${TESSERA_VIEWER_CC}"
)
target_link_libraries(tessera_http PUBLIC tessera_tiles civetweb::civetweb-cpp nlohmann_json::nlohmann_json)
