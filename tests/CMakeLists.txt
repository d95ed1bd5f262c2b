include(GoogleTest)
# Test-support headers are included as "integration/...", "support/...".
include_directories(${CMAKE_CURRENT_SOURCE_DIR})

# The test programs build at -O0 in every build; the libraries and programs under test
# keep the build's optimisation (-O2 plain, -O1 for the sanitizers). Test bodies do
# little work of their own, and their sources are the largest part of a build
# (docs/reliability.md, "Sanitizers"): CI builds three times (deploy/test.sh). Nothing
# timed lives here: benchmarks are the app's and gateway/bench's.
add_compile_options(-O0)

# tessera_unit_test(NAME SOURCES... LIBS ... [LABELS ...])
function(tessera_unit_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE TESSERA_DATA_DIR="${TESSERA_DATA_DIR}")
  # One label per target ("unit" unless given): a list would be split into
  # separate PROPERTIES arguments by gtest_discover_tests.
  set(label unit)
  if(T_LABELS)
    set(label ${T_LABELS})
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

tessera_unit_test(core_test
  SOURCES core/Pose2Test.cc core/WorldGridTest.cc core/PolarModelTest.cc core/FastAtan2Test.cc
    core/IntegerDivisionTest.cc core/LogEscapeTest.cc core/Utf8Test.cc
  LIBS tessera_core)
tessera_unit_test(tf_test
  SOURCES tf/Transform3Test.cc tf/PlanarProjectionTest.cc tf/TransformHistoryTest.cc tf/TransformBufferTest.cc
    tf/SensorPoseLookupTest.cc tf/PoseWaitQueueTest.cc
  LIBS tessera_tf Threads::Threads)
# The app's signal watcher (a source of the tessera executable, not of a library).
tessera_unit_test(shutdown_signal_test
  SOURCES app/ShutdownSignalTest.cc ${PROJECT_SOURCE_DIR}/app/ShutdownSignal.cc
  LIBS Threads::Threads)
target_include_directories(shutdown_signal_test PRIVATE ${PROJECT_SOURCE_DIR})
# The environment `tessera demo` and `bench` give their children (app/ChildProcess.cc).
tessera_unit_test(child_environment_test
  SOURCES app/ChildEnvironmentTest.cc ${PROJECT_SOURCE_DIR}/app/ChildProcess.cc
  LIBS tessera_core)
target_include_directories(child_environment_test PRIVATE ${PROJECT_SOURCE_DIR})
# Fusion's start-up heap prefault (app/HeapPrefault.cc): changes malloc's global
# settings, so a test binary of its own.
tessera_unit_test(heap_prefault_test
  SOURCES app/HeapPrefaultTest.cc ${PROJECT_SOURCE_DIR}/app/HeapPrefault.cc
  LIBS tessera_core)
target_include_directories(heap_prefault_test PRIVATE ${PROJECT_SOURCE_DIR})
# Every numeric option of every `tessera` command refuses NaN, infinities and values out
# of range with a message and an exit status, not an abort (the built binary, run).
tessera_unit_test(option_refusal_test
  SOURCES app/OptionRefusalTest.cc
  LABELS app)
target_compile_definitions(option_refusal_test PRIVATE TESSERA_BIN="$<TARGET_FILE:tessera>")
add_dependencies(option_refusal_test tessera)
# Every option of every `tessera` command shows its default, its unit and its choices
# in --help (app/CliHelp.h), walked over the app main() parses; --version; and options
# refused before a command's slow start-up (the built binary, run).
tessera_unit_test(cli_help_test
  SOURCES app/CliHelpTest.cc
  LIBS tessera_app
  LABELS app)
target_compile_definitions(cli_help_test PRIVATE TESSERA_BIN="$<TARGET_FILE:tessera>")
add_dependencies(cli_help_test tessera)
tessera_unit_test(carmen_log_reader_test
  SOURCES components/CarmenLineTest.cc components/CarmenLogReaderTest.cc components/CarmenLogReaderRealLogTest.cc
          components/GzipLineStreamTest.cc
  LIBS tessera_sensors)
tessera_unit_test(sim_world_test
  SOURCES components/SimWorldTest.cc components/SimulatedLaserTest.cc
  LIBS tessera_sensors)
tessera_unit_test(dirac_model_test
  SOURCES components/DiracModelTest.cc
  LIBS tessera_sensors)
tessera_unit_test(telemetric_model_test
  SOURCES components/TelemetricModelTest.cc components/TelemetricScanModelTest.cc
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
tessera_unit_test(cpu_warp_simd_test
  SOURCES fusion/CpuWarpSimdTest.cc
  LIBS tessera_fusion tessera_sensors)
# The per-instruction-set objects export their entry points and nothing else: an
# inline function or template they emitted for the linker to pick could run AVX-512
# code on a CPU without it (fusion/cpu/LaneTables.h).
add_test(NAME LaneKernelObjects.ExportOnlyTheirEntryPoints
  COMMAND ${CMAKE_COMMAND} -DOBJECTS=$<TARGET_OBJECTS:tessera_lane_kernels> -DALLOWED=FillRowAvx2|FillRowAvx512
    -P ${CMAKE_CURRENT_SOURCE_DIR}/fusion/check_exported_symbols.cmake)
set_tests_properties(LaneKernelObjects.ExportOnlyTheirEntryPoints PROPERTIES LABELS unit)
tessera_unit_test(beam_directions_test
  SOURCES fusion/BeamDirectionsTest.cc
  LIBS tessera_fusion)
tessera_unit_test(gl_warp_test
  SOURCES fusion/GlWarpTest.cc
  LIBS tessera_gl
  LABELS gl)
# The triangles a batch draws hold every cell the box filter changes.
tessera_unit_test(model_coverage_test
  SOURCES fusion/ModelCoverageTest.cc
  LIBS tessera_gl
  LABELS gl)
# GridFuser with its grid kept on the GPU against the host grid: 200 CSAIL scans,
# three simulated sensors, a moving region, a shard.
tessera_unit_test(grid_fuser_resident_test
  SOURCES fusion/GridFuserResidentTest.cc
  LIBS tessera_gl tessera_sensors
  LABELS gl)
tessera_unit_test(depth_test
  SOURCES components/DepthScanTest.cc components/KinectModelTest.cc components/DepthImageIoTest.cc
  LIBS tessera_depth_io)
# The sensor processes' loops over a fake sink (no DDS).
tessera_unit_test(sensor_loops_test
  SOURCES components/LaserPipelineTest.cc components/SimLaserSourceTest.cc components/CarmenLogReplayTest.cc
    components/DepthFrameReplayTest.cc
  LIBS tessera_depth_io)
tessera_unit_test(wavelet_test
  SOURCES wavelet/WaveletMapTest.cc wavelet/PolarFootprintTest.cc wavelet/WaveletRasterizerTest.cc
    wavelet/WaveletMapCodecTest.cc wavelet/HaarStepTest.cc
  LIBS tessera_wavelet)
tessera_unit_test(world_map_test
  SOURCES gateway/WorldMapTest.cc gateway/MapStoreTest.cc gateway/MapStoreSafetyTest.cc gateway/BlockMaxPyramidTest.cc
  LIBS tessera_worldmap)
tessera_unit_test(map_feed_test
  SOURCES gateway/MapFeedTest.cc gateway/VehicleGroupsTest.cc
  LIBS tessera_mapfeed)
tessera_unit_test(map_update_codec_test
  SOURCES dds/MapUpdateCodecTest.cc
  LIBS tessera_dds)
tessera_unit_test(tiles_test
  SOURCES gateway/TilePyramidTest.cc gateway/TileRendererTest.cc gateway/WorldGridMapSourceTest.cc
    gateway/MapExportTest.cc gateway/TarArchiveTest.cc
  LIBS tessera_tiles)
tessera_unit_test(tile_cache_test
  SOURCES gateway/TileCacheTest.cc
  LIBS tessera_tiles)
tessera_unit_test(http_test
  SOURCES gateway/HttpServerTest.cc gateway/HttpServerLoadTest.cc gateway/MetricsTest.cc
    gateway/http/BearerAuthTest.cc gateway/http/EarlyRefusalTest.cc gateway/http/ExportEndpointTest.cc gateway/http/MetricsEndpointTest.cc
    gateway/http/RouterTest.cc gateway/http/StatusEndpointTest.cc gateway/http/TileEndpointTest.cc
    gateway/http/ViewerEndpointTest.cc gateway/http/WebSocketFeedTest.cc gateway/http/FoxgloveFeedTest.cc
  LIBS tessera_http tessera_worldmap)
tessera_unit_test(foxglove_test
  SOURCES gateway/foxglove/FoxgloveProtocolTest.cc gateway/foxglove/OccupancyGridMessagesTest.cc
    gateway/foxglove/TfMessagesTest.cc
  LIBS tessera_foxglove)
tessera_unit_test(dds_codec_test
  SOURCES dds/SensorModelCodecTest.cc dds/Ros2ScanCodecTest.cc dds/Ros2ImageCodecTest.cc dds/Ros2TfCodecTest.cc dds/KeyGuardedTypeTest.cc
  LIBS tessera_dds)
tessera_unit_test(sensor_identity_test
  SOURCES dds/SensorIdentityTest.cc
  LIBS tessera_dds)
tessera_unit_test(fusion_model_reader_test
  SOURCES dds/FusionModelReaderIdentityTest.cc
  LIBS tessera_fusion_dds
  LABELS dds)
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
# ROS 2 scans posed by rt/tf, rt/tf_static and rt/odom, in-process: a test robot's
# writers, the source on its own participant, the closed loop through SimWorld.
tessera_unit_test(ros2_tf_posed_scan_test
  SOURCES integration/Ros2TfPosedScanTest.cc
  LIBS tessera_sensor_dds tessera_fusion
  LABELS integration)
target_include_directories(ros2_tf_posed_scan_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# The ROS 2 depth camera source in-process: a Fast DDS camera and tf publisher, a fake sink.
add_executable(ros2_depth_source_test integration/Ros2DepthSourceTest.cc)
target_link_libraries(ros2_depth_source_test PRIVATE tessera_sensor_dds GTest::gtest GTest::gtest_main)
target_include_directories(ros2_depth_source_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
gtest_discover_tests(ros2_depth_source_test PROPERTIES LABELS "integration" DISCOVERY_TIMEOUT 60)

# Deployment (deploy/, docs/deploy.md): the Fast DDS profiles as loaded by every
# process, then the whole system across network namespaces and in containers.
# The last two need root (and ip netns / podman); without them they report skipped.
tessera_unit_test(deploy_profiles_test
  SOURCES deploy/ProfilesTest.cc
  LIBS tessera_dds
  LABELS dds deploy)
target_compile_definitions(deploy_profiles_test PRIVATE TESSERA_PROFILES_DIR="${PROJECT_SOURCE_DIR}/deploy/profiles")

# `cmake --install` into an empty prefix, the installed binary run from an empty
# directory with the trees hidden, the units through systemd-analyze verify
# (tests/deploy/install_test.sh). Plain builds only: it checks the installation,
# and the demo it runs is the sanitizers' already (DemoTest).
if(TESSERA_SANITIZE STREQUAL "none")
  add_test(NAME install_tree
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/install_test.sh --build ${PROJECT_BINARY_DIR} --source ${PROJECT_SOURCE_DIR})
  set_tests_properties(install_tree PROPERTIES LABELS "deploy" TIMEOUT 300)
endif()

add_test(NAME multihost_namespaces
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/multihost_test.sh
    --tessera $<TARGET_FILE:tessera> --profiles ${PROJECT_SOURCE_DIR}/deploy/profiles --data ${TESSERA_DATA_DIR})
# The three deployment tests below mostly wait (replays at their rate, faults held for
# seconds, images unpacking), so each runs beside the rest of the suite, not alone;
# they share the host's podman, nftables and namespaces, so one at a time
# (RESOURCE_LOCK). COST: a fresh build has no timings yet, and CTest starts the
# costliest first, so that these long ones start at once and the short ones fill the
# other slot.
set_tests_properties(multihost_namespaces PROPERTIES LABELS "multihost" SKIP_RETURN_CODE 77 TIMEOUT 600
  RESOURCE_LOCK host_deployment COST 900)

# Builds Debian images (debootstrap + apt inside podman; cached in /var/cache/tessera,
# so only a machine's first run downloads: docs/deploy.md, "Tests"). On by default,
# as CI must run it; TESSERA_CONTAINER_TESTS=0 skips it (e.g. a laptop
# without podman's prerequisites: the test also skips itself, naming what is missing).
add_test(NAME containers_compose
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/run_if_enabled.sh TESSERA_CONTAINER_TESTS
    "builds the images from deploy/containers with debootstrap and apt"
    bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/container_test.sh
    --source ${PROJECT_SOURCE_DIR} --tessera $<TARGET_FILE:tessera> --data ${TESSERA_DATA_DIR})
set_tests_properties(containers_compose PROPERTIES LABELS "containers" SKIP_RETURN_CODE 77 TIMEOUT 1800
  RESOURCE_LOCK host_deployment COST 700)

# The Debian package from this build (cpack) installed with apt in a fresh Debian 12
# container, its demo serving a tile (tests/deploy/package_test.sh). Same switch as
# the compose test: TESSERA_CONTAINER_TESTS=0 skips it.
if(TESSERA_SANITIZE STREQUAL "none")
  add_test(NAME package_deb
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/run_if_enabled.sh TESSERA_CONTAINER_TESTS
      "installs the .deb with apt in a fresh Debian 12 container"
      bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/package_test.sh --build ${PROJECT_BINARY_DIR} --source ${PROJECT_SOURCE_DIR})
  set_tests_properties(package_deb PROPERTIES LABELS "containers" SKIP_RETURN_CODE 77 TIMEOUT 900
    RESOURCE_LOCK host_deployment COST 800)
endif()

# --- Fusion at scale ---
tessera_unit_test(fusion_scale_test
  SOURCES fusion/SensorQueuesTest.cc fusion/RateMeterTest.cc fusion/LatencyHistogramTest.cc
          fusion/SensorHealthTest.cc fusion/RollingWindowTest.cc fusion/OccupancyRasterTest.cc
          fusion/StageTimesTest.cc
  LIBS tessera_fusion)
# The fusion service's loop without DDS: batching, sequence gaps, grid and deltas.
tessera_unit_test(fusion_service_test
  SOURCES fusion/FusionServiceTest.cc fusion/FusionServiceLogTest.cc fusion/FusionServiceIdentityTest.cc
    fusion/FusionServiceSourceStatusTest.cc fusion/FusionStageStatsTest.cc fusion/FieldOfViewTest.cc
  LIBS tessera_fusion_service)
# `bench fusion`'s result and JSON from its measurements and fusion's stats (no DDS run).
tessera_unit_test(fusion_report_test
  SOURCES bench/FusionReportTest.cc
  LIBS tessera_bench)
# `bench wavelet --method live`: the live path's replay against the gateway path by hand.
tessera_unit_test(wavelet_live_replay_test
  SOURCES bench/WaveletLiveReplayTest.cc
  LIBS tessera_bench)
# `bench wavelet --method exhaustive` and `--compare-algorithms` on a synthetic log.
tessera_unit_test(wavelet_benchmark_test
  SOURCES bench/WaveletBenchmarkTest.cc
  LIBS tessera_bench)
# bench warp --batch: the gl kinds' batches into the grid kept on the GPU.
tessera_unit_test(resident_batch_test
  SOURCES bench/ResidentBatchBenchmarkTest.cc
  LIBS tessera_bench
  LABELS gl)

# Fusion service end to end: health (SIGKILL, join/leave) and the ROS 2 map.
foreach(t fusion_health_test:FusionHealthTest fusion_ros2_map_test:FusionRos2MapTest)
  string(REPLACE ":" ";" parts ${t})
  list(GET parts 0 name)
  list(GET parts 1 src)
  add_executable(${name} integration/${src}.cc)
  target_link_libraries(${name} PRIVATE tessera_dds GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE TESSERA_BIN="$<TARGET_FILE:tessera>")
  add_dependencies(${name} tessera)
  gtest_discover_tests(${name} PROPERTIES LABELS "integration" DISCOVERY_TIMEOUT 60)
endforeach()
# A sensor process's tessera/source_status reaching fusion's tessera/sensor_status
# (in one process, on real Fast DDS), and its identity check.
tessera_unit_test(source_status_test
  SOURCES integration/SourceStatusTest.cc
  LIBS tessera_fusion_dds tessera_sensor_dds
  LABELS integration)
# --- end fusion at scale ---

# `tessera fusion --backend gl` with its grid on the GPU, fed by two lossless log replays.
add_executable(fusion_gl_resident_test integration/FusionGlResidentTest.cc)
target_link_libraries(fusion_gl_resident_test PRIVATE nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_include_directories(fusion_gl_resident_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(fusion_gl_resident_test PRIVATE TESSERA_BIN="$<TARGET_FILE:tessera>"
  TESSERA_DATA_DIR="${TESSERA_DATA_DIR}")
add_dependencies(fusion_gl_resident_test tessera)
gtest_discover_tests(fusion_gl_resident_test PROPERTIES LABELS "integration;gl" DISCOVERY_TIMEOUT 60)
# The laser's fast-replay cap (--replay-max-hz) and the values it refuses.
add_executable(laser_replay_test integration/LaserReplayTest.cc)
target_link_libraries(laser_replay_test PRIVATE GTest::gtest GTest::gtest_main)
target_include_directories(laser_replay_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(laser_replay_test PRIVATE TESSERA_BIN="$<TARGET_FILE:tessera>"
  TESSERA_DATA_DIR="${TESSERA_DATA_DIR}")
add_dependencies(laser_replay_test tessera)
gtest_discover_tests(laser_replay_test PROPERTIES LABELS "integration" DISCOVERY_TIMEOUT 60)

# The gateway's crash and restart on its map file, and the map files it does not
# start on: real processes.
add_executable(gateway_persistence_test integration/GatewayPersistenceTest.cc integration/GatewayPersistenceRefusalTest.cc)
target_link_libraries(gateway_persistence_test PRIVATE nlohmann_json::nlohmann_json PNG::PNG GTest::gtest GTest::gtest_main)
target_include_directories(gateway_persistence_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(gateway_persistence_test PRIVATE TESSERA_BIN="$<TARGET_FILE:tessera>"
  TESSERA_DATA_DIR="${TESSERA_DATA_DIR}")
add_dependencies(gateway_persistence_test tessera)
gtest_discover_tests(gateway_persistence_test PROPERTIES LABELS "integration" DISCOVERY_TIMEOUT 60)

# Crash and restart (docs/reliability.md): SIGKILL the laser, the
# gateway and fusion in turn during a replay; the final map against an uninterrupted run.
add_executable(crash_restart_test integration/CrashRestartTest.cc)
target_link_libraries(crash_restart_test PRIVATE tessera_worldmap nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_include_directories(crash_restart_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(crash_restart_test PRIVATE TESSERA_BIN="$<TARGET_FILE:tessera>"
  TESSERA_DATA_DIR="${TESSERA_DATA_DIR}")
add_dependencies(crash_restart_test tessera)
gtest_discover_tests(crash_restart_test PROPERTIES LABELS "integration" DISCOVERY_TIMEOUT 60)

add_executable(demo_test integration/DemoTest.cc)
target_link_libraries(demo_test PRIVATE nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_include_directories(demo_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(demo_test PRIVATE TESSERA_BIN="$<TARGET_FILE:tessera>")
add_dependencies(demo_test tessera)
# RUN_SERIAL: it counts /dev/shm segments and processes, which tests running beside it would add.
gtest_discover_tests(demo_test PROPERTIES LABELS "integration" RUN_SERIAL TRUE DISCOVERY_TIMEOUT 60)

# --- DDS Security (SECURITY.md): a fresh test CA per test from
# deploy/security/make-test-ca.sh (in a temp dir), one participant, then real processes. ---
foreach(t security_options_test:SecurityOptionsTest security_deployment_test:SecureDeploymentTest)
  string(REPLACE ":" ";" parts ${t})
  list(GET parts 0 name)
  list(GET parts 1 src)
  add_executable(${name} security/${src}.cc)
  # tessera_sensor_dds: the impersonating sensor of SecureDeploymentTest writes through it.
  target_link_libraries(${name} PRIVATE tessera_sensor_dds nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE TESSERA_BIN="$<TARGET_FILE:tessera>"
    TESSERA_MAKE_TEST_CA="${PROJECT_SOURCE_DIR}/deploy/security/make-test-ca.sh")
  add_dependencies(${name} tessera)
  gtest_discover_tests(${name} PROPERTIES LABELS "security" DISCOVERY_TIMEOUT 60)
endforeach()
# --- end DDS Security ---

# --- Fusion sharded by region ---
# The partition of chunks into shards, and the sharded service against the unsharded one.
tessera_unit_test(fusion_shard_test
  SOURCES fusion/ShardPartitionTest.cc fusion/FusionServiceShardTest.cc
  LIBS tessera_fusion_service)
# The DDS content filter that delivers a shard only what can touch it, and filtered
# shards against the unsharded service.
tessera_unit_test(shard_filter_test
  SOURCES dds/ShardModelFilterTest.cc
  LIBS tessera_shard_filter tessera_fusion_service)
# --- end fusion sharded by region ---

# --- wavelet octree ---
# The 3D wavelet octree (wavelet/WaveletOctree.h) against a dense reference, and its file.
tessera_unit_test(wavelet_octree_test
  SOURCES wavelet/WaveletOctreeTest.cc wavelet/WaveletOctreeCodecTest.cc
  LIBS tessera_wavelet)
# --- end wavelet octree ---

# --- fusion shards at the gateway ---
# Several fusion shards on one domain as the gateway hears them (gateway/MapFeed,
# WorldMap): statuses per shard, deltas of disjoint chunks into one map.
tessera_unit_test(map_feed_shards_test
  SOURCES gateway/MapFeedShardsTest.cc
  LIBS tessera_mapfeed)
# The shard fields of tessera/fusion_status on the wire, and an older sample without them.
tessera_unit_test(fusion_status_wire_test
  SOURCES dds/FusionStatusWireTest.cc
  LIBS tessera_dds)
# Two real `tessera fusion --shard I/2`, a simulated laser and a gateway.
add_executable(fusion_shards_test integration/FusionShardsTest.cc)
target_link_libraries(fusion_shards_test PRIVATE nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_include_directories(fusion_shards_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(fusion_shards_test PRIVATE TESSERA_BIN="$<TARGET_FILE:tessera>")
add_dependencies(fusion_shards_test tessera)
gtest_discover_tests(fusion_shards_test PROPERTIES LABELS "integration" DISCOVERY_TIMEOUT 60)
# --- end fusion shards at the gateway ---

# --- depth frames into the wavelet octree ---
# One depth frame per insert (wavelet/DepthFrameOctreeInserter.h): rays by hand, the
# per-frame dedupe, an analytic room against a dense reference, refused frames.
tessera_unit_test(depth_frame_octree_inserter_test
  SOURCES wavelet/DepthFrameOctreeInserterTest.cc
  LIBS tessera_wavelet_depth)
# --- end depth frames into the wavelet octree ---

# --- octree slice and PLY ---
# Reads of the wavelet octree: the navigation slice into a 2D grid (wavelet/OctreeSlice.h)
# and the PLY export (wavelet/OctreePly.h), by hand and on the fused depth-frame room.
tessera_unit_test(octree_slice_ply_test
  SOURCES wavelet/OctreeSliceTest.cc wavelet/OctreePlyTest.cc
  LIBS tessera_wavelet_depth)
# --- end octree slice and PLY ---

# --- octomap octree comparator ---
# `bench octree`'s OctoMap comparator (bench/OctomapOctreeComparator.h): its points are
# the inserter's rays; on a wall OctoMap and the wavelet octree agree.
tessera_unit_test(octomap_octree_comparator_test
  SOURCES bench/OctomapOctreeComparatorTest.cc
  LIBS tessera_bench_octomap)
# --- end octomap octree comparator ---

# --- Sensor participant re-creation under DDS Security (begin)
# dds/SensorConnection.h: its options, an unsecured participant that is never
# re-created, and secured ones (a fresh test CA) re-created until fusion matches.
add_executable(sensor_connection_test security/SensorConnectionTest.cc)
target_link_libraries(sensor_connection_test PRIVATE tessera_sensor_dds nlohmann_json::nlohmann_json GTest::gtest
  GTest::gtest_main)
target_include_directories(sensor_connection_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# TESSERA_BIN: the security fixture's headers name the binary; this test starts no process.
target_compile_definitions(sensor_connection_test PRIVATE TESSERA_BIN="$<TARGET_FILE:tessera>"
  TESSERA_MAKE_TEST_CA="${PROJECT_SOURCE_DIR}/deploy/security/make-test-ca.sh")
gtest_discover_tests(sensor_connection_test PROPERTIES LABELS "security" DISCOVERY_TIMEOUT 60)
# --- Sensor participant re-creation under DDS Security (end)

# --- Multi-host sharded fusion (begin)
# Two fusion shards, two gateways and three replayed vehicles, each on a network
# namespace of its own (deploy/multihost_shards_test.sh, helpers in multihost_lib.sh
# and multihost_maps.py, shared with multihost_namespaces): the merged map against
# unsharded references, each shard's received and foreign counts, a SIGKILLed and
# restarted shard, both gateways' tiles. Same host resources as multihost_namespaces.
add_test(NAME multihost_shards
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/multihost_shards_test.sh
    --tessera $<TARGET_FILE:tessera> --profiles ${PROJECT_SOURCE_DIR}/deploy/profiles --data ${TESSERA_DATA_DIR})
set_tests_properties(multihost_shards PROPERTIES LABELS "multihost" SKIP_RETURN_CODE 77 TIMEOUT 600
  RESOURCE_LOCK host_deployment COST 400)
# --- Multi-host sharded fusion (end)

# --- Map windows per vehicle (begin)
# Two `tessera laser --source sim --vehicle a|b` and a fusion: rt/a/map, rt/b/map and
# rt/a/map_updates, each window on its own car, read with the project's QoS and codecs.
add_executable(fusion_vehicle_maps_test integration/FusionVehicleMapsTest.cc)
target_link_libraries(fusion_vehicle_maps_test PRIVATE tessera_dds GTest::gtest GTest::gtest_main)
target_include_directories(fusion_vehicle_maps_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(fusion_vehicle_maps_test PRIVATE TESSERA_BIN="$<TARGET_FILE:tessera>")
add_dependencies(fusion_vehicle_maps_test tessera)
gtest_discover_tests(fusion_vehicle_maps_test PROPERTIES LABELS "integration" DISCOVERY_TIMEOUT 60)
# --- Map windows per vehicle (end)

# --- Reliability: the fuzz smoke run (every libFuzzer target 30 s, less for those with a
# TIME_DIVISOR in fuzz/CMakeLists.txt, ASan + UBSan, its
# own clang build folder). Why 30 s, and the hour-long run: docs/reliability.md,
# "Fuzzing". It keeps both cores busy, at the lowest priority (nice 19), so it runs
# beside the suite and takes the CPU the other tests leave while they wait: a fuzz
# target's time is wall time, the tests keep theirs. Costliest, so started first. ---
add_test(NAME fuzz_smoke
  COMMAND nice -n 19 bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_smoke.sh --source ${PROJECT_SOURCE_DIR}
    --build ${CMAKE_BINARY_DIR}/sanitize-address --seconds 30 --jobs 2)
set_tests_properties(fuzz_smoke PROPERTIES LABELS "fuzz" SKIP_RETURN_CODE 77 TIMEOUT 1800 COST 1000)
# The bad-input matrix: one test per cell, BadInput.<Boundary>_<Kind> (docs/reliability.md).
tessera_unit_test(reliability_test
  SOURCES reliability/BadInputCarmenTest.cc reliability/BadInputDepthTest.cc reliability/BadInputSensorModelTest.cc
    reliability/BadInputRos2ScanTest.cc reliability/BadInputRos2TfTest.cc reliability/BadInputGridTest.cc reliability/BadInputGatewayFeedTest.cc
    reliability/BadInputMapFileTest.cc reliability/BadInputHttpTest.cc
  LIBS tessera_sensors tessera_depth_io tessera_dds tessera_fusion tessera_mapfeed tessera_http ZLIB::ZLIB
  LABELS reliability)

# --- The viewer end to end (docs/viewer.md): `tessera demo` and the page in headless
# Chromium, driven by playwright-core from gateway/web's npm ci. Skipped (77) without
# /usr/bin/chromium. RUN_SERIAL: a demo plus a browser on two cores.
add_test(NAME viewer_chromium
  COMMAND "${TESSERA_NODE}" "${CMAKE_CURRENT_SOURCE_DIR}/integration/viewer_test.mjs"
    --tessera "$<TARGET_FILE:tessera>" --web-dir "${TESSERA_WEB_BIN}"
    --out "${CMAKE_CURRENT_BINARY_DIR}/viewer_screenshot.png")
set_tests_properties(viewer_chromium PROPERTIES LABELS "viewer" SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
# The gateway's /foxglove endpoint with Foxglove's own client libraries (docs/gateway.md
# "Foxglove"): fusion, gateway and a simulated laser, FoxgloveClient over ws, the map
# decoded by @foxglove/rosmsg2-serialization against /map.pgm. gateway/web/viewer.cmake
# requires node at configure time, so this test has no skip: it runs wherever the
# build does. RUN_SERIAL: three processes on two cores.
add_test(NAME foxglove_client
  COMMAND "${TESSERA_NODE}" "${CMAKE_CURRENT_SOURCE_DIR}/integration/foxglove_test.mjs"
    --tessera "$<TARGET_FILE:tessera>" --web-dir "${TESSERA_WEB_BIN}"
    --out-dir "${CMAKE_CURRENT_BINARY_DIR}/foxglove")
set_tests_properties(foxglove_client PROPERTIES LABELS "foxglove" TIMEOUT 180 RUN_SERIAL TRUE)
# --- end viewer ---
