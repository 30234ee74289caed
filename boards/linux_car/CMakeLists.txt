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
