# Test suites mirror the source tree; every test carries a ctest label (unit, sim, cross, ...).

# solar_add_gtest(NAME name SOURCES ... LIBS ... LABELS ... [PREFIX p.])
# PREFIX names the ctest tests "p.Suite.Test": a binary built again from another's sources (in
# another configuration) must not share its test names, or their properties would merge.
function(solar_add_gtest)
  cmake_parse_arguments(T "" "NAME;PREFIX" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest_main solar::warnings)
  # One label per call: gtest_discover_tests flattens lists given in PROPERTIES.
  gtest_discover_tests(${T_NAME} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       TEST_PREFIX "${T_PREFIX}" PROPERTIES LABELS ${T_LABELS})
endfunction()

# Everything cross-built runs under qemu-user and carries the label `cross` as well.
if(CMAKE_CROSSCOMPILING)
  set_property(DIRECTORY APPEND PROPERTY LABELS cross)
endif()

# The allocation counter lives with the self-test (which counts on the car too).
add_library(solar_test_support ALIAS solar_alloc_counter)

add_subdirectory(core)
add_subdirectory(hal)
add_subdirectory(apps)
add_subdirectory(boards)
add_subdirectory(target)
if(SOLAR_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
