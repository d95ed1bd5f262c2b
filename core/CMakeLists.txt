# Pure core: Eigen only. No DDS, GL or sockets.
add_library(tessera_core
  Expected.cc
  LogEscape.cc
  Utf8.cc
  PolarModel.cc
  WorldGrid.cc
)
target_include_directories(tessera_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(tessera_core PUBLIC Eigen3::Eigen)
