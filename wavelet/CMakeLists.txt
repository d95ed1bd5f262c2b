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
)
target_link_libraries(tessera_wavelet PUBLIC tessera_core ZLIB::ZLIB)

