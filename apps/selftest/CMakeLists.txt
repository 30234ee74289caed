# apps/selftest: the on-target self-test (linux_car) and the allocation counter it and the
# tests use.
add_library(solar_alloc_counter STATIC alloc_counter.cpp)
target_include_directories(solar_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(solar_alloc_counter PRIVATE solar::warnings)

# The learner's golden vectors (core only: built with every preset, tested on host and aarch64).
add_library(solar_golden STATIC golden.cpp golden_write.cpp)
target_include_directories(solar_golden PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(solar_golden PUBLIC solar::core PRIVATE solar::warnings)

# The checks, shared with solar-drive's pre-arm checks on the car.
add_library(solar_selftest_checks STATIC checks.cpp check_loop.cpp check_track.cpp)
target_include_directories(solar_selftest_checks PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(solar_selftest_checks PUBLIC solar::linux_car solar::drive solar_golden
                      PRIVATE solar::warnings)
target_compile_definitions(solar_selftest_checks PUBLIC EIGEN_RUNTIME_NO_MALLOC)

if(SOLAR_BOARD STREQUAL "linux_car")
  # The same checks for the drive built with the fixed-point learner (solar-drive-fixed),
  # compiled apart: check_loop.cpp holds a drive::Brain, whose learner type the define changes
  # (one program must not see two definitions of it).
  add_library(solar_selftest_checks_fixed STATIC checks.cpp check_loop.cpp check_track.cpp)
  target_include_directories(solar_selftest_checks_fixed PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(solar_selftest_checks_fixed PUBLIC solar::linux_car solar::drive
                        solar_golden PRIVATE solar::warnings)
  target_compile_definitions(solar_selftest_checks_fixed PUBLIC EIGEN_RUNTIME_NO_MALLOC
                             SOLAR_FIXED_LEARNER)
endif()

if(SOLAR_BOARD STREQUAL "linux_car")
  add_executable(solar-selftest main.cpp)
  target_link_libraries(solar-selftest PRIVATE solar_selftest_checks solar_alloc_counter
                        solar::cli11 solar::warnings)
  install(TARGETS solar-selftest RUNTIME DESTINATION bin)
endif()
