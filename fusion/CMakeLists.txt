# Warp backends and the fusion core: pure (core + Eigen + Boost.Geometry headers).
add_library(tessera_fusion
  ModelFootprint.cc
  WarpBackend.cc
  SamplingWarp.cc
  GridFuser.cc
  ExactOverlayWarp.cc
  LineWarp.cc
  CpuWarp.cc
  cpu/WorkerPool.cc
  cpu/BeamTables.cc
  cpu/BeamCopy.cc
  cpu/ZeroRadii.cc
  cpu/StarPolygon.cc
  cpu/CandidateRows.cc
  cpu/RowWalk.cc
  # Fusion at scale: queues, rates, health, rolling window, ROS raster.
  RateMeter.cc
  LatencyHistogram.cc
  SensorHealth.cc
  RollingWindow.cc
  OccupancyRaster.cc
)
target_link_libraries(tessera_fusion PUBLIC tessera_core Threads::Threads)

# The GPU path: headless EGL + OpenGL. An adapter: the only fusion code that sees GL.
find_package(OpenGL REQUIRED COMPONENTS EGL OpenGL)
add_library(tessera_gl
  EglContext.cc
  GlWarp.cc
  gl/GlName.cc
  gl/GlProgram.cc
)
target_link_libraries(tessera_gl PUBLIC tessera_fusion OpenGL::EGL OpenGL::OpenGL)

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
