cmake_minimum_required(VERSION 3.22)
project(tessera VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# Unity builds by default: each target's sources compile in batches of eight, so the
# heavy headers (Fast DDS, CLI11, nlohmann-json, GoogleTest, OpenCV) are parsed and
# their templates instantiated once a batch instead of once a file, and CI builds
# three trees (deploy/test.sh). The rule this sets: a name in a source file's
# anonymous namespace is unique within its target (a clash is a compile error, never
# silent). -DCMAKE_UNITY_BUILD=OFF makes one-file rebuilds quicker while editing.
if(NOT DEFINED CMAKE_UNITY_BUILD)
  set(CMAKE_UNITY_BUILD ON CACHE BOOL "Compile each target's sources in batches (unity build)")
endif()

# Sanitizers: one enum-like option rather than several booleans.
set(TESSERA_SANITIZE "none" CACHE STRING "Sanitizer build: none, address (ASan+UBSan) or thread (TSan)")
set_property(CACHE TESSERA_SANITIZE PROPERTY STRINGS none address thread)
option(TESSERA_FUZZ "Build libFuzzer targets (needs clang++)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)
if(TESSERA_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
elseif(TESSERA_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(NOT TESSERA_SANITIZE STREQUAL "none")
  message(FATAL_ERROR "TESSERA_SANITIZE must be none, address or thread, got '${TESSERA_SANITIZE}'")
endif()

if(TESSERA_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TESSERA_FUZZ needs clang++ (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  # Every library is instrumented for coverage; only the fuzz targets link libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
# Boost.Geometry (the exact overlay), Beast and Asio (the gateway's HTTP server): headers only.
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

# OpenCV from Debian's per-module -dev packages. Their CMake config ships only in
# libopencv-dev, which pulls every module (about 1 GB), so the three we use are
# found directly and wrapped as imported targets.
find_path(OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(m core imgproc imgcodecs)
  find_library(OPENCV_${m}_LIBRARY opencv_${m} REQUIRED)
  add_library(opencv_${m} UNKNOWN IMPORTED)
  set_target_properties(opencv_${m} PROPERTIES IMPORTED_LOCATION ${OPENCV_${m}_LIBRARY}
    INTERFACE_INCLUDE_DIRECTORIES ${OPENCV_INCLUDE_DIR})
endforeach()

include(GNUInstallDirs)
include(CTest)
enable_testing()

# Data beside the clone (never copied into the repository).
set(TESSERA_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Real datasets (shared/data)")

add_subdirectory(core)
add_subdirectory(tf)
add_subdirectory(idl)
add_subdirectory(dds)
add_subdirectory(components)
add_subdirectory(wavelet)
add_subdirectory(fusion)
add_subdirectory(gateway)
add_subdirectory(bench)
add_subdirectory(app)
add_subdirectory(tests)
if(TESSERA_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# Install rules and the Debian package (docs/deploy.md, "Install, the Debian package
# and a service per role").
include(deploy/package/Install.cmake)
include(deploy/package/Package.cmake)
