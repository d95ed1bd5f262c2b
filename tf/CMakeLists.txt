# Transforms between frames over time (tf2's model without ROS): pure, Eigen and
# tessera_core only. The DDS side (rt/tf, rt/tf_static) feeds it from dds/.
add_library(tessera_tf
  Transform3.cc
  PlanarProjection.cc
  LookupFailure.cc
  TransformHistory.cc
  TransformBuffer.cc
  SensorPoseLookup.cc
)
target_include_directories(tessera_tf PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(tessera_tf PUBLIC tessera_core Eigen3::Eigen)
