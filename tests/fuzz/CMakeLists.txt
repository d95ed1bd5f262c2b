# libFuzzer targets, one per parser/decoder (built with -DTESSERA_FUZZ=ON and clang++).
# Each takes libFuzzer's flags, e.g. `fuzz_carmen_line -max_total_time=60 tests/fuzz/corpus/carmen_line`.
# TIME_DIVISOR n (read by fuzz_smoke.sh, one line per target): the target runs
# --seconds / n, for a small parser whose coverage stops growing in a fraction of it.
function(tessera_fuzz_target name)
  cmake_parse_arguments(F "" "TIME_DIVISOR" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

tessera_fuzz_target(fuzz_carmen_line SOURCES fuzz_carmen_line.cc LIBS tessera_sensors)
tessera_fuzz_target(fuzz_tile_path SOURCES fuzz_tile_path.cc LIBS tessera_tiles)
tessera_fuzz_target(fuzz_sensor_model SOURCES fuzz_sensor_model.cc LIBS tessera_dds)
tessera_fuzz_target(fuzz_kinect_pgm SOURCES fuzz_kinect_pgm.cc LIBS tessera_depth_io)
tessera_fuzz_target(fuzz_tum_depth_png SOURCES fuzz_tum_depth_png.cc LIBS tessera_depth_io)
tessera_fuzz_target(fuzz_wavelet_map SOURCES fuzz_wavelet_map.cc LIBS tessera_wavelet)
tessera_fuzz_target(fuzz_wavelet_octree SOURCES fuzz_wavelet_octree.cc LIBS tessera_wavelet)
tessera_fuzz_target(fuzz_map_file SOURCES fuzz_map_file.cc LIBS tessera_worldmap)
tessera_fuzz_target(fuzz_map_update SOURCES fuzz_map_update.cc LIBS tessera_dds tessera_worldmap)
tessera_fuzz_target(fuzz_http_request SOURCES fuzz_http_request.cc LIBS tessera_http)
tessera_fuzz_target(fuzz_tum_associations SOURCES fuzz_tum_associations.cc LIBS tessera_depth_io TIME_DIVISOR 3)
tessera_fuzz_target(fuzz_tum_camera_yaml SOURCES fuzz_tum_camera_yaml.cc LIBS tessera_depth_io TIME_DIVISOR 3)
tessera_fuzz_target(fuzz_kinect_calibration SOURCES fuzz_kinect_calibration.cc LIBS tessera_depth_io TIME_DIVISOR 3)
tessera_fuzz_target(fuzz_ros2_scan SOURCES fuzz_ros2_scan.cc LIBS tessera_dds tessera_sensors TIME_DIVISOR 2)
tessera_fuzz_target(fuzz_ros2_tf SOURCES fuzz_ros2_tf.cc LIBS tessera_dds TIME_DIVISOR 2)
tessera_fuzz_target(fuzz_ros2_image SOURCES fuzz_ros2_image.cc LIBS tessera_dds tessera_sensors TIME_DIVISOR 2)
tessera_fuzz_target(fuzz_grid_chunk SOURCES fuzz_grid_chunk.cc LIBS tessera_dds tessera_worldmap TIME_DIVISOR 2)
