solar_add_gtest(NAME test_drive_can
  SOURCES drive/test_can_protocol.cpp drive/test_modes.cpp
  LIBS solar::drive_protocol
  LABELS unit)
target_compile_definitions(test_drive_can PRIVATE SOLAR_DBC_FILE="${SOLAR_DBC_FILE}")

solar_add_gtest(NAME test_drive_rc_bridge
  SOURCES drive/test_rc_bridge.cpp
  LIBS solar::drive solar::linux_car
  LABELS unit)

solar_add_gtest(NAME test_selftest
  SOURCES selftest/test_golden.cpp
  LIBS solar_golden
  LABELS unit)

if(SOLAR_BUILD_TOOLS AND SOLAR_BOARD STREQUAL "host_sim")
  solar_add_gtest(NAME test_drive_loop
    SOURCES drive/test_drive_loop.cpp
    LIBS solar_drive_host_sim
    LABELS unit)
  add_dependencies(test_drive_loop photos)
  solar_add_gtest(NAME test_drive_safety
    SOURCES drive/test_safety.cpp
    LIBS solar_drive_host_sim
    LABELS unit)
  # Fault injection (issue [10]): the medium, camera, bus, receiver and clock failing.
  solar_add_gtest(NAME test_drive_faults
    SOURCES drive/test_faults.cpp
    LIBS solar_drive_host_sim
    LABELS unit)
  # The soak (issue [10]): 10 simulated minutes here; README gives the 10-hour command.
  solar_add_gtest(NAME test_drive_soak
    SOURCES drive/test_soak.cpp
    LIBS solar_drive_host_sim
    LABELS soak)
  solar_add_gtest(NAME test_drive_alloc
    SOURCES drive/test_drive_alloc.cpp
    LIBS solar_drive_host_sim solar_test_support
    LABELS unit)
  add_dependencies(test_drive_alloc photos)
  solar_add_gtest(NAME test_drive_log
    SOURCES drive/test_drive_log.cpp
    LIBS solar_drive_host_sim nlohmann_json::nlohmann_json
    LABELS unit)
  target_compile_definitions(test_drive_log PRIVATE SOLAR_CLI="$<TARGET_FILE:solar>")
  add_dependencies(test_drive_log solar)
  solar_add_gtest(NAME test_drive_session
    SOURCES drive/test_session.cpp
    LIBS solar_drive_host_sim
    LABELS unit)
  # The drive built with the fixed-point learner: its model files (also under the sanitizers),
  # and the allocation test again as fixed.DriveLoopAlloc.* (68 s: label sim; not in host-asan,
  # where the float one runs).
  solar_add_gtest(NAME test_drive_fixed
    SOURCES drive/test_drive_fixed.cpp
    LIBS solar_drive_host_sim_fixed
    LABELS unit)
  if(NOT SOLAR_SANITIZE)
    solar_add_gtest(NAME test_drive_alloc_fixed
      SOURCES drive/test_drive_alloc.cpp
      LIBS solar_drive_host_sim_fixed solar_test_support
      LABELS sim
      PREFIX fixed.)
    add_dependencies(test_drive_alloc_fixed photos)
  endif()
  # The closed-loop figures run in host only (the sanitized build would take an hour for them).
  if(NOT SOLAR_SANITIZE)
    solar_add_gtest(NAME test_drive_closed_loop
      SOURCES drive/test_closed_loop.cpp
      LIBS solar_drive_host_sim
      LABELS sim)
    add_dependencies(test_drive_closed_loop photos)
  endif()
endif()
