# Warp backends and the fusion core: pure.
add_library(tessera_fusion
  SamplingWarp.cc
  GridFuser.cc
)
target_link_libraries(tessera_fusion PUBLIC tessera_core Threads::Threads)
