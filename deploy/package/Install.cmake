# `cmake --install build --prefix P` (docs/deploy.md, "cmake --install"): besides the binary
# and its man page (app/CMakeLists.txt), the files a deployment reads, under
# P/share/tessera, the docs under P/share/doc/tessera, and the services
# (InstallSystemFiles.cmake, at install time). Nothing installed names the source
# or build tree: the viewer is inside the binary, and paths are given as options.
include(GNUInstallDirs)
set(TESSERA_SHARE_DIR ${CMAKE_INSTALL_DATADIR}/tessera)
install(FILES ${PROJECT_SOURCE_DIR}/deploy/profiles/discovery-server.xml ${PROJECT_SOURCE_DIR}/deploy/profiles/lan.xml
  ${PROJECT_SOURCE_DIR}/deploy/profiles/locked-down.xml
  DESTINATION ${TESSERA_SHARE_DIR}/profiles)
install(FILES ${PROJECT_SOURCE_DIR}/deploy/security/governance.xml DESTINATION ${TESSERA_SHARE_DIR}/security)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/deploy/security/make-test-ca.sh DESTINATION ${TESSERA_SHARE_DIR}/security)
install(FILES ${PROJECT_SOURCE_DIR}/deploy/systemd/laser.env.example ${PROJECT_SOURCE_DIR}/deploy/systemd/depth.env.example
  DESTINATION ${TESSERA_SHARE_DIR}/systemd)
install(FILES ${PROJECT_SOURCE_DIR}/deploy/grafana/tessera-dashboard.json DESTINATION ${TESSERA_SHARE_DIR}/grafana)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/SECURITY.md ${PROJECT_SOURCE_DIR}/docs/deploy.md
  DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(CODE "set(TESSERA_SOURCE_DIR \"${PROJECT_SOURCE_DIR}\")\nset(TESSERA_BINARY_DIR \"${PROJECT_BINARY_DIR}\")")
install(SCRIPT ${CMAKE_CURRENT_LIST_DIR}/InstallSystemFiles.cmake)
