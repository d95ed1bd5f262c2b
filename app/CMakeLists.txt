# The one command users learn: `tessera <role> ...`. Its commands are a library so
# that tests/app/CliHelpTest.cc walks the very options main() parses.
add_library(tessera_app STATIC
  TesseraApp.cc
  CliHelp.cc
  ShutdownSignal.cc
  ChildProcess.cc
  HeapPrefault.cc
  OptionChecks.cc
  Ros2PoseCli.cc
  DemoCommand.cc
  LaserCommand.cc
  FusionCommand.cc
  GatewayCommand.cc
  ModelCommand.cc
  DepthCommand.cc
  BenchCommand.cc
  BenchWarpCommand.cc
  BenchWaveletCommand.cc
  BenchWireCommand.cc
  BenchFusionCommand.cc
  BenchTfCommand.cc
  BenchOctreeCommand.cc
)
target_link_libraries(tessera_app PUBLIC tessera_sensors tessera_depth_io tessera_fusion tessera_warp_factory
  tessera_wavelet tessera_worldmap tessera_mapfeed tessera_http tessera_dds tessera_fusion_dds tessera_sensor_dds tessera_bench CLI11::CLI11)

# `tessera --version`: the project's version and the commit it was built from. The
# commit is read at every build, not only when CMake configures, so that a rebuild
# after a new commit names it; the header is rewritten only when it changes.
set(TESSERA_VERSION_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/TesseraVersion.h)
add_custom_target(tessera_version_header
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${TESSERA_VERSION_HEADER}
    -DVERSION=${PROJECT_VERSION} -P ${CMAKE_CURRENT_SOURCE_DIR}/WriteVersionHeader.cmake
  BYPRODUCTS ${TESSERA_VERSION_HEADER}
  COMMENT "tessera --version: reading the commit"
  VERBATIM)
add_dependencies(tessera_app tessera_version_header)
target_include_directories(tessera_app PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)

add_executable(tessera main.cc)
target_link_libraries(tessera PRIVATE tessera_app)

# `tessera bench warp` and `bench octree` with the OctoMap comparator rows: a program of
# its own, so that `tessera` links no comparator.
add_executable(tessera-bench-octomap
  BenchOctomapMain.cc
  BenchWarpCommand.cc
  BenchOctreeCommand.cc
  CliHelp.cc
  OptionChecks.cc
)
target_link_libraries(tessera-bench-octomap PRIVATE tessera_bench tessera_bench_octomap CLI11::CLI11)

# tessera(1), written from the built binary's --help (app/WriteManPage.cmake).
set(TESSERA_MAN_PAGE ${CMAKE_CURRENT_BINARY_DIR}/tessera.1)
add_custom_command(OUTPUT ${TESSERA_MAN_PAGE}
  COMMAND ${CMAKE_COMMAND} -DTESSERA=$<TARGET_FILE:tessera> -DOUTPUT=${TESSERA_MAN_PAGE}
    -DVERSION=${PROJECT_VERSION} -P ${CMAKE_CURRENT_SOURCE_DIR}/WriteManPage.cmake
  DEPENDS tessera ${CMAKE_CURRENT_SOURCE_DIR}/WriteManPage.cmake
  COMMENT "tessera.1 from tessera --help"
  VERBATIM)
add_custom_target(tessera_man_page ALL DEPENDS ${TESSERA_MAN_PAGE})

# What `cmake --install` puts in the prefix (deploy/package/Install.cmake has the rest).
install(TARGETS tessera RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${TESSERA_MAN_PAGE} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
