# The benchmarks behind `tessera bench` (warp, wavelet, fusion, wire, tf) as a library: the
# commands in app/ only turn options into these calls.
add_library(tessera_bench
  MachineDescription.cc
  JsonReportFile.cc
  RemapComparator.cc
  WarpBenchmark.cc
  ResidentBatchBenchmark.cc
  WarpReport.cc
  WaveletBenchmark.cc
  WaveletReport.cc
  WaveletLiveReplay.cc
  FusionBenchmark.cc
  FusionReport.cc
  WireBenchmark.cc
  TfBenchmark.cc
  OctreeBenchmark.cc
)
target_include_directories(tessera_bench PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(tessera_bench PUBLIC tessera_sensors tessera_warp_factory tessera_wavelet tessera_dds tessera_tf
  tessera_fusion_dds tessera_mapfeed tessera_depth_io tessera_wavelet_depth
  nlohmann_json::nlohmann_json opencv_core opencv_imgproc)

# The OctoMap comparators of `bench warp` and `bench octree`, apart so that only
# tessera-bench-octomap (app/) links OctoMap and the product binary `tessera` links no comparator.
find_package(octomap REQUIRED)
add_library(tessera_bench_octomap
  OctomapComparator.cc
  OctomapOctreeComparator.cc
)
target_include_directories(tessera_bench_octomap SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(tessera_bench_octomap PUBLIC tessera_bench PRIVATE ${OCTOMAP_LIBRARIES})
