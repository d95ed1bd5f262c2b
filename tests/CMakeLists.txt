include(GoogleTest)

# tessera_unit_test(NAME SOURCES... LIBS ... [LABELS ...])
function(tessera_unit_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE TESSERA_DATA_DIR="${TESSERA_DATA_DIR}")
  set(labels unit ${T_LABELS})
  gtest_discover_tests(${name} PROPERTIES LABELS "${labels}" DISCOVERY_TIMEOUT 60)
endfunction()

tessera_unit_test(core_test
  SOURCES core/Pose2Test.cc core/WorldGridTest.cc core/PolarModelTest.cc core/FastAtan2Test.cc
  LIBS tessera_core)
tessera_unit_test(carmen_log_reader_test
  SOURCES components/CarmenLogReaderTest.cc
  LIBS tessera_sensors)
tessera_unit_test(sim_world_test
  SOURCES components/SimWorldTest.cc components/SimulatedLaserTest.cc
  LIBS tessera_sensors)
tessera_unit_test(dirac_model_test
  SOURCES components/DiracModelTest.cc
  LIBS tessera_sensors)
tessera_unit_test(telemetric_model_test
  SOURCES components/TelemetricModelTest.cc
  LIBS tessera_sensors)
tessera_unit_test(fusion_test
  SOURCES fusion/SamplingWarpTest.cc fusion/GridFuserTest.cc
  LIBS tessera_fusion tessera_sensors)
tessera_unit_test(warp_suite_test
  SOURCES fusion/WarpBackendSuiteTest.cc
  LIBS tessera_warp_factory tessera_sensors)
tessera_unit_test(cpu_warp_test
  SOURCES fusion/CpuWarpTest.cc
  LIBS tessera_fusion)
tessera_unit_test(gl_warp_test
  SOURCES fusion/GlWarpTest.cc
  LIBS tessera_gl
  LABELS gl)
tessera_unit_test(depth_test
  SOURCES components/DepthTest.cc
  LIBS tessera_depth_io)
tessera_unit_test(wavelet_test
  SOURCES gateway/WaveletMapTest.cc
  LIBS tessera_wavelet)
tessera_unit_test(tiles_test
  SOURCES gateway/TilePyramidTest.cc gateway/TileRendererTest.cc
  LIBS tessera_tiles)
tessera_unit_test(http_test
  SOURCES gateway/HttpServerTest.cc
  LIBS tessera_http)
tessera_unit_test(dds_codec_test
  SOURCES dds/SensorModelCodecTest.cc dds/Ros2ScanCodecTest.cc
  LIBS tessera_dds)
tessera_unit_test(dds_loopback_test
  SOURCES dds/DdsLoopbackTest.cc
  LIBS tessera_dds
  LABELS dds)

# End to end: real processes, real DDS on loopback, HTTP tiles.
add_executable(walking_skeleton_test integration/WalkingSkeletonTest.cc)
target_link_libraries(walking_skeleton_test PRIVATE tessera_sensors tessera_dds nlohmann_json::nlohmann_json
  GTest::gtest GTest::gtest_main PNG::PNG ZLIB::ZLIB)
target_include_directories(walking_skeleton_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(walking_skeleton_test PRIVATE
  TESSERA_DATA_DIR="${TESSERA_DATA_DIR}" TESSERA_BIN="$<TARGET_FILE:tessera>")
add_dependencies(walking_skeleton_test tessera)
gtest_discover_tests(walking_skeleton_test PROPERTIES LABELS "integration" DISCOVERY_TIMEOUT 60)

add_executable(ros2_scan_test integration/Ros2ScanTest.cc)
target_link_libraries(ros2_scan_test PRIVATE tessera_dds GTest::gtest GTest::gtest_main)
target_include_directories(ros2_scan_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(ros2_scan_test PRIVATE TESSERA_BIN="$<TARGET_FILE:tessera>")
add_dependencies(ros2_scan_test tessera)
gtest_discover_tests(ros2_scan_test PROPERTIES LABELS "integration" DISCOVERY_TIMEOUT 60)
