# tests/target: the emulated car computer (qemu-system-aarch64 with Debian's arm64 kernel). The
# two guest helpers are built with every preset; the test runs in the aarch64 preset.
add_executable(solar-target-gamepad vgamepad.cpp)
target_link_libraries(solar-target-gamepad PRIVATE solar::warnings)
add_executable(solar-target-can candecode.cpp)
target_link_libraries(solar-target-can PRIVATE solar::drive_protocol solar::warnings)

if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64" AND
   SOLAR_BOARD STREQUAL "linux_car")
  add_test(NAME target.EmulatedCarComputer
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-target.sh ${CMAKE_BINARY_DIR}/bin
                   ${CMAKE_BINARY_DIR}/_target)
  # Alone: the guest's idle time runs in real time, and a loaded host stretches the boot and the
  # scripted drive towards the timeout (its step times count instructions: run-target.sh).
  set_tests_properties(target.EmulatedCarComputer PROPERTIES LABELS "target" TIMEOUT 300 RUN_SERIAL TRUE)
  # The .deb a car builder installs: built by CPack, contents and unit checked.
  add_test(NAME package.DebianPackage
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check-deb.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(package.DebianPackage PROPERTIES LABELS "cross" TIMEOUT 120)
endif()
