# Finds solar's dependencies. Eigen everywhere; GoogleTest, OpenCV, CLI11, JSON and
# Google Benchmark where they are used. tools/setup-deps.sh installs all of them.

# Eigen is header-only and architecture-independent, so a cross build uses the host's
# headers; CMake's cross search (sysroot only) would not find its package file.
find_package(Eigen3 3.4 QUIET CONFIG)
if(NOT TARGET Eigen3::Eigen)
  find_path(SOLAR_EIGEN3_INCLUDE_DIR Eigen/Core PATHS /usr/include/eigen3 NO_CMAKE_FIND_ROOT_PATH
            REQUIRED)
  add_library(Eigen3::Eigen INTERFACE IMPORTED)
  set_target_properties(Eigen3::Eigen PROPERTIES INTERFACE_INCLUDE_DIRECTORIES
                                                 ${SOLAR_EIGEN3_INCLUDE_DIR})
endif()

# Header-only libraries from Debian's -dev packages that the car computer's programs use too
# (toml++ for the car's config file, CLI11 for their command lines). A cross build must not put
# the host's /usr/include on its path (its C library headers would shadow the target's), so it
# sees each library through a folder holding only a link to it.
set(SOLAR_HEADER_LINKS ${CMAKE_BINARY_DIR}/_header_links)
foreach(lib toml++ CLI)
  if(NOT EXISTS /usr/include/${lib})
    message(FATAL_ERROR "/usr/include/${lib} is missing: run tools/setup-deps.sh")
  endif()
  file(MAKE_DIRECTORY ${SOLAR_HEADER_LINKS})
  file(CREATE_LINK /usr/include/${lib} ${SOLAR_HEADER_LINKS}/${lib} SYMBOLIC)
endforeach()
add_library(solar_tomlplusplus INTERFACE)
add_library(solar::tomlplusplus ALIAS solar_tomlplusplus)
target_include_directories(solar_tomlplusplus SYSTEM INTERFACE ${SOLAR_HEADER_LINKS}/toml++)
add_library(solar_cli11 INTERFACE)
add_library(solar::cli11 ALIAS solar_cli11)
target_include_directories(solar_cli11 SYSTEM INTERFACE ${SOLAR_HEADER_LINKS})

if(SOLAR_BUILD_TESTS)
  if(CMAKE_CROSSCOMPILING)
    # Debian's `googletest` package ships the sources: build them for the target.
    set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
    set(BUILD_GMOCK ON CACHE BOOL "" FORCE)
    add_subdirectory(/usr/src/googletest ${CMAKE_BINARY_DIR}/_deps/googletest EXCLUDE_FROM_ALL)
    # googletest's own CMake defines the GTest:: aliases used below.
  else()
    find_package(GTest REQUIRED)
  endif()
  include(GoogleTest)
endif()

if(SOLAR_BUILD_TOOLS)
  find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio video ml tracking)
  find_package(CLI11 REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(fmt REQUIRED)
  if(SOLAR_BUILD_BENCHMARKS)
    find_package(benchmark REQUIRED)
  endif()
endif()
