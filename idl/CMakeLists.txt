# DDS types: generated into the build tree by fastddsgen at build time.
set(TESSERA_IDLS SensorModel Grid Status Ros2LaserScan)
set(GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${GEN_DIR})
set(GEN_SOURCES)
foreach(name ${TESSERA_IDLS})
  set(outs ${GEN_DIR}/${name}.cxx ${GEN_DIR}/${name}.h ${GEN_DIR}/${name}PubSubTypes.cxx ${GEN_DIR}/${name}PubSubTypes.h)
  add_custom_command(
    OUTPUT ${outs}
    # -cs: case-sensitive identifiers (fastddsgen 2.3 rejects some names otherwise).
    COMMAND ${FASTDDSGEN} -cs -replace -d ${GEN_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.idl
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.idl
    COMMENT "fastddsgen ${name}.idl"
    VERBATIM)
  list(APPEND GEN_SOURCES ${GEN_DIR}/${name}.cxx ${GEN_DIR}/${name}PubSubTypes.cxx)
endforeach()
add_library(tessera_idl ${GEN_SOURCES})
# Generated code is not ours to warn about.
target_compile_options(tessera_idl PRIVATE -w)
target_include_directories(tessera_idl SYSTEM PUBLIC ${GEN_DIR})
target_link_libraries(tessera_idl PUBLIC fastrtps fastcdr)
