# boards/linux_car: the car computer's devices (V4L2, sysfs PWM / PCA9685, evdev gamepad or CAN RC
# bridge, SocketCAN) and its TOML configuration. Linux only, no OpenCV; built on the host too so
# that its host tests (fake sysfs tree, PCA9685 register model, recorded evdev streams) run.
add_library(solar_linux_car STATIC
  src/camera_v4l2.cpp src/servo_sysfs_pwm.cpp src/servo_pca9685.cpp src/rc_gamepad.cpp
  src/can_socket.cpp src/car_config.cpp)
add_library(solar::linux_car ALIAS solar_linux_car)
target_include_directories(solar_linux_car PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(solar_linux_car PUBLIC solar::hal solar::posix
                      PRIVATE solar::tomlplusplus solar::warnings)
# The fuzz build (tests/fuzz) reads car.toml as the car does: toml++'s internal assertions off
# (NDEBUG, as in every optimised build). Some of toml++ 3.3's are preconditions that malformed
# text breaks (marzer/tomlplusplus#301); the car's build skips them, so its fuzzing must too, and
# what happens after them (a parse error, or a finding) is what counts.
if(SOLAR_FUZZ)
  set_source_files_properties(src/car_config.cpp PROPERTIES COMPILE_DEFINITIONS NDEBUG)
endif()
