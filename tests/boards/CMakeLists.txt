# Board tests: boards/posix everywhere (host and cross), host_sim on the host only.
solar_add_gtest(NAME test_posix
  SOURCES posix/test_storage_file.cpp posix/test_watchdog_notify.cpp
  LIBS solar::posix
  LABELS unit)

if(SOLAR_BUILD_TOOLS)
  solar_add_gtest(NAME test_host_sim
    SOURCES host_sim/test_render.cpp host_sim/test_render_photo.cpp host_sim/test_world.cpp
    LIBS solar::host_sim opencv_imgcodecs opencv_imgproc
    LABELS unit)
  add_dependencies(test_host_sim photos)

  # Whole-lap teacher runs: slower, labelled `sim`.
  solar_add_gtest(NAME test_host_sim_laps
    SOURCES host_sim/test_teacher_laps.cpp
    LIBS solar::host_sim
    LABELS sim)
  add_dependencies(test_host_sim_laps photos)
endif()

# The car computer's devices against the nearest real things a host has (a temporary sysfs
# tree, a PCA9685 register model, recorded evdev streams); the real kernel drivers are met in
# tests/target.
solar_add_gtest(NAME test_linux_car
  SOURCES linux_car/test_servos.cpp linux_car/test_rc_config.cpp linux_car/test_camera_checks.cpp
  LIBS solar::linux_car
  LABELS unit)
target_compile_definitions(test_linux_car PRIVATE
  SOLAR_SHIPPED_CAR_TOML="${PROJECT_SOURCE_DIR}/boards/linux_car/deploy/car.toml")
