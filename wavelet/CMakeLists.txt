# The wavelet world map (paper 001, docs/wavelet.md): pure, over tessera_core (Eigen);
# zlib only for the map file's CRC-32. The gateway's world map and fusion may both use it.
add_library(tessera_wavelet
  LevelReader.cc
  PolarFootprint.cc
  WaveletMap.cc
  WaveletMapCodec.cc
  WaveletRasterizer.cc
  # The 3D octree (WaveletOctree.h): the standard library and tessera_core only.
  WaveletOctree.cc
  WaveletOctreeCodec.cc
  # Reads of the octree: the navigation slice into a WorldGrid, the PLY export.
  OctreeSlice.cc
  OctreePly.cc
)
target_link_libraries(tessera_wavelet PUBLIC tessera_core ZLIB::ZLIB)
# Unity build (deploy/build.sh): the 2D map's and the octree's sources each use their own
# detail namespace (wavelet_detail, octree_detail) at file scope, so each is a group of its own.
set_target_properties(tessera_wavelet PROPERTIES UNITY_BUILD_MODE GROUP)
set_source_files_properties(LevelReader.cc PolarFootprint.cc WaveletMap.cc WaveletMapCodec.cc WaveletRasterizer.cc
  TARGET_DIRECTORY tessera_wavelet PROPERTIES UNITY_GROUP map2d)
set_source_files_properties(WaveletOctree.cc WaveletOctreeCodec.cc OctreeSlice.cc OctreePly.cc
  TARGET_DIRECTORY tessera_wavelet PROPERTIES UNITY_GROUP octree)

# Depth frames into the octree (DepthFrameOctreeInserter.h): a library of its own so that
# the map's users do not link the sensor models; pure (core, tf's Transform3, the Kinect model).
add_library(tessera_wavelet_depth DepthFrameOctreeInserter.cc)
target_link_libraries(tessera_wavelet_depth PUBLIC tessera_wavelet tessera_sensors tessera_tf Threads::Threads)
