# The viewer page served at / (docs/viewer.md), included from gateway/CMakeLists.txt
# so that the generated ViewerHtml.cc is a source of tessera_http in that directory.
#
# 1. npm ci installs the exact versions of package-lock.json (Leaflet; playwright-core
#    for tests/integration/viewer_test.mjs; Foxglove's client libraries and ws for
#    tests/integration/foxglove_test.mjs) into <build>/gateway/web/node_modules.
#    Nothing is fetched at run time and nothing from a CDN.
# 2. InlineViewer.cmake inlines leaflet.js/.css and the viewer's own viewer.js/.css
#    into index.html: one self-contained page, so the server needs one route.
# 3. EmbedViewer.cmake turns that page into a byte array (kViewerHtml).
# Everything generated lives in the build tree.
find_program(TESSERA_NPM npm)
find_program(TESSERA_NODE node)  # also runs tests/integration/viewer_test.mjs
if(NOT TESSERA_NPM OR NOT TESSERA_NODE)
  message(FATAL_ERROR
    "npm or node not found: the gateway's viewer bundles Leaflet from the npm registry at build "
    "time. Install the Debian packages nodejs and npm (bash deploy/install-deps.sh does).")
endif()

set(TESSERA_WEB_SRC "${CMAKE_CURRENT_SOURCE_DIR}/web")
set(TESSERA_WEB_BIN "${CMAKE_CURRENT_BINARY_DIR}/web")
# Read by tests/CMakeLists.txt: where node_modules (playwright-core) ends up.
set(TESSERA_WEB_BIN "${TESSERA_WEB_BIN}" CACHE INTERNAL "build folder of the viewer (node_modules)")
file(MAKE_DIRECTORY "${TESSERA_WEB_BIN}")

set(TESSERA_NPM_STAMP "${TESSERA_WEB_BIN}/npm-ci.stamp")
set(TESSERA_LEAFLET_DIST "${TESSERA_WEB_BIN}/node_modules/leaflet/dist")
add_custom_command(
  OUTPUT "${TESSERA_NPM_STAMP}"
  BYPRODUCTS "${TESSERA_LEAFLET_DIST}/leaflet.js" "${TESSERA_LEAFLET_DIST}/leaflet.css"
  COMMAND "${CMAKE_COMMAND}" -E copy "${TESSERA_WEB_SRC}/package.json" "${TESSERA_WEB_SRC}/package-lock.json"
          "${TESSERA_WEB_BIN}"
  # --prefer-offline: the npm cache serves what it has, the registry the rest.
  COMMAND "${TESSERA_NPM}" ci --prefix "${TESSERA_WEB_BIN}" --prefer-offline --no-audit --no-fund
          --loglevel=error
  COMMAND "${CMAKE_COMMAND}" -E touch "${TESSERA_NPM_STAMP}"
  DEPENDS "${TESSERA_WEB_SRC}/package.json" "${TESSERA_WEB_SRC}/package-lock.json"
  COMMENT "npm ci: Leaflet, playwright-core and Foxglove's client for the viewer and its tests"
  VERBATIM)

set(TESSERA_VIEWER_PAGE "${TESSERA_WEB_BIN}/index.html")
add_custom_command(
  OUTPUT "${TESSERA_VIEWER_PAGE}"
  COMMAND "${CMAKE_COMMAND}"
          "-DTEMPLATE=${TESSERA_WEB_SRC}/index.html"
          "-DLEAFLET_JS=${TESSERA_LEAFLET_DIST}/leaflet.js"
          "-DLEAFLET_CSS=${TESSERA_LEAFLET_DIST}/leaflet.css"
          "-DVIEWER_JS=${TESSERA_WEB_SRC}/viewer.js"
          "-DVIEWER_CSS=${TESSERA_WEB_SRC}/viewer.css"
          "-DOUT=${TESSERA_VIEWER_PAGE}"
          -P "${TESSERA_WEB_SRC}/InlineViewer.cmake"
  DEPENDS "${TESSERA_NPM_STAMP}" "${TESSERA_WEB_SRC}/index.html" "${TESSERA_WEB_SRC}/viewer.js"
          "${TESSERA_WEB_SRC}/viewer.css" "${TESSERA_WEB_SRC}/InlineViewer.cmake"
  COMMENT "Inlining Leaflet into the viewer page"
  VERBATIM)

set(TESSERA_VIEWER_CC "${CMAKE_CURRENT_BINARY_DIR}/ViewerHtml.cc")
add_custom_command(
  OUTPUT "${TESSERA_VIEWER_CC}"
  COMMAND "${CMAKE_COMMAND}" "-DIN=${TESSERA_VIEWER_PAGE}" "-DOUT=${TESSERA_VIEWER_CC}"
          -P "${TESSERA_WEB_SRC}/EmbedViewer.cmake"
  DEPENDS "${TESSERA_VIEWER_PAGE}" "${TESSERA_WEB_SRC}/EmbedViewer.cmake"
  COMMENT "Embedding the viewer page"
  VERBATIM)
