# Warp backends and the fusion core: pure (core + Eigen + Boost.Geometry headers).
add_library(tessera_fusion
  ModelFootprint.cc
  ShardPartition.cc
  WarpBackend.cc
  SamplingWarp.cc
  GridFuser.cc
  GridFuserResident.cc
  ExactOverlayWarp.cc
  LineWarp.cc
  CpuWarp.cc
  cpu/WorkerPool.cc
  cpu/BeamTables.cc
  cpu/BeamDirections.cc
  cpu/BeamCopy.cc
  cpu/ZeroRadii.cc
  cpu/StarPolygon.cc
  cpu/CandidateRows.cc
  cpu/RowWalk.cc
  cpu/SimdLevel.cc
  # Fusion at scale: queues, rates, health, rolling window, ROS raster.
  RateMeter.cc
  LatencyHistogram.cc
  StageTimes.cc
  ThreadCpu.cc
  SensorHealth.cc
  RollingWindow.cc
  OccupancyRaster.cc
  FieldOfView.cc
  # The triangles a GPU batch draws (GlWarp).
  ModelCoverage.cc
)
target_link_libraries(tessera_fusion PUBLIC tessera_core Threads::Threads)
# The row kernels of each instruction set, chosen at run time (fusion/cpu/SimdLevel.h),
# apart as objects so that a test can check they export nothing but their entry points
# (fusion/cpu/LaneTables.h says why). No contraction into FMA: the near cells' values
# are the scalar walk's bit for bit (fusion/cpu/LaneWalk.h). Elsewhere than x86-64
# they build as stubs that are never selected.
add_library(tessera_lane_kernels OBJECT cpu/LaneWalkAvx2.cc cpu/LaneWalkAvx512.cc)
target_include_directories(tessera_lane_kernels PRIVATE ${PROJECT_SOURCE_DIR})
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  set_source_files_properties(cpu/LaneWalkAvx2.cc PROPERTIES COMPILE_OPTIONS "-mavx2;-ffp-contract=off")
  set_source_files_properties(cpu/LaneWalkAvx512.cc PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx2;-ffp-contract=off")
endif()
target_sources(tessera_fusion PRIVATE $<TARGET_OBJECTS:tessera_lane_kernels>)

# The GPU path: headless EGL + OpenGL. An adapter: the only fusion code that sees GL.
find_package(OpenGL REQUIRED COMPONENTS EGL OpenGL)
add_library(tessera_gl
  EglContext.cc
  GlWarp.cc
  gl/GlName.cc
  gl/GlProgram.cc
)
target_link_libraries(tessera_gl PUBLIC tessera_fusion OpenGL::EGL OpenGL::OpenGL ${CMAKE_DL_LIBS})

# Backends by name, for the fusion service, the benchmarks and the shared test suite.
add_library(tessera_warp_factory
  WarpBackendFactory.cc
)
target_link_libraries(tessera_warp_factory PUBLIC tessera_fusion tessera_gl)

# The fusion service without DDS: queues, health, batching, publication through
# FusionSink (its DDS adapter is dds/FusionNode), and its lane policy.
add_library(tessera_fusion_service
  FusionService.cc
  FusionStats.cc
  FusionLanes.cc
)
target_link_libraries(tessera_fusion_service PUBLIC tessera_fusion tessera_warp_factory nlohmann_json::nlohmann_json)
