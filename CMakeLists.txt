# solar: online-learning firmware for a camera-driven RC car (channel representations, qHebb).
cmake_minimum_required(VERSION 3.25)
project(solar VERSION 0.1.0 DESCRIPTION "Adaptive-supervision online learning for a camera-driven car"
        LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(SOLAR_WERROR "Treat compiler warnings as errors" OFF)
option(SOLAR_BUILD_TESTS "Build the GoogleTest suites" ON)
option(SOLAR_BUILD_TOOLS "Build the host CLI and benchmarks (needs OpenCV, CLI11, JSON)" ON)
option(SOLAR_BUILD_BENCHMARKS "Build the Google Benchmark programs (with SOLAR_BUILD_TOOLS)" ON)
set(SOLAR_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address;undefined")
set(SOLAR_BOARD "host_sim" CACHE STRING "Board the firmware is built for (host_sim, linux_car)")
# The CNN peer of `solar bench peers` needs Debian's libtorch-dev; a sanitized build leaves it out
# (libtorch is not built with the sanitizers; the host build tests it).
if(SOLAR_SANITIZE)
  option(SOLAR_WITH_TORCH "Build the CNN peer of solar bench peers with libtorch" OFF)
else()
  option(SOLAR_WITH_TORCH "Build the CNN peer of solar bench peers with libtorch" ON)
endif()
option(SOLAR_CORE_ONLY "Only core and the bare-metal programs for a Cortex-M3 (preset mcu)" OFF)
option(SOLAR_FUZZ "Only the libFuzzer targets of tests/fuzz (preset fuzz, clang)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(SolarWarnings)
# Math functions here never set errno (nothing reads it), so the compiler may inline and
# vectorise sqrt, which stays exact: the learner's batched roots (qhebb.hpp) rely on it for speed.
add_compile_options(-fno-math-errno)
include(SolarHostIsa)

if(SOLAR_CORE_ONLY)
  # A microcontroller: core, the MPS2 AN385 board and its programs, tested under
  # qemu-system-arm. Eigen is its only dependency (headers, from the host).
  find_path(SOLAR_EIGEN3_INCLUDE_DIR Eigen/Core PATHS /usr/include/eigen3 NO_CMAKE_FIND_ROOT_PATH
            REQUIRED)
  add_library(Eigen3::Eigen INTERFACE IMPORTED)
  set_target_properties(Eigen3::Eigen PROPERTIES INTERFACE_INCLUDE_DIRECTORIES
                                                 ${SOLAR_EIGEN3_INCLUDE_DIR})
  add_subdirectory(core)
  add_subdirectory(boards/mps2_an385)
  add_subdirectory(apps/mcu)
  enable_testing()
  add_subdirectory(tests/mcu)
  return()
endif()

include(SolarSanitizers)

if(SOLAR_FUZZ)
  # The fuzz targets (tests/fuzz) and what they read with: core, the HAL, the boards' parsers,
  # the drive app's headers and two of the CLI's sources. Everything is instrumented for
  # libFuzzer's coverage (fuzzer-no-link); only the targets link its driver.
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SOLAR_FUZZ needs clang (libFuzzer): use the preset fuzz")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
  set(SOLAR_BUILD_BENCHMARKS OFF)
  set(SOLAR_BUILD_TESTS OFF)
  include(SolarDeps)
  add_subdirectory(core)
  add_subdirectory(hal)
  add_subdirectory(boards/posix)
  add_subdirectory(boards/linux_car)
  add_subdirectory(boards/host_sim)
  add_subdirectory(apps/drive)
  enable_testing()
  add_subdirectory(tests/fuzz)
  return()
endif()

include(SolarDeps)

add_subdirectory(core)
add_subdirectory(hal)
add_subdirectory(boards/posix)
add_subdirectory(boards/linux_car)
if(SOLAR_BUILD_TOOLS)
  add_subdirectory(boards/host_sim)
endif()
add_subdirectory(apps)
if(SOLAR_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(SOLAR_BOARD STREQUAL "linux_car")
  include(SolarPackage)
endif()
if(SOLAR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
