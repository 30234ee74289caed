# The car computer's Debian package (CPack DEB, arm64): the binaries, the systemd unit, the
# config in /etc/solar, the model folder /var/lib/solar and a udev rule naming the camera.
# Built by `cmake --build --preset aarch64 --target package` (README, "On a real car").
set(SOLAR_DEPLOY_DIR ${CMAKE_SOURCE_DIR}/boards/linux_car/deploy)
install(FILES ${SOLAR_DEPLOY_DIR}/solar-drive.service DESTINATION lib/systemd/system)
install(FILES ${SOLAR_DEPLOY_DIR}/70-solar-camera.rules DESTINATION lib/udev/rules.d)
install(FILES ${SOLAR_DEPLOY_DIR}/car.toml DESTINATION /etc/solar)
install(DIRECTORY DESTINATION /var/lib/solar)
install(FILES ${CMAKE_SOURCE_DIR}/README.md ${CMAKE_SOURCE_DIR}/LICENSE DESTINATION share/doc/solar)
install(FILES ${CMAKE_SOURCE_DIR}/boards/linux_car/README.md DESTINATION share/doc/solar
        RENAME linux_car.md)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME solar)
set(CPACK_PACKAGE_CONTACT "solar developers <solar@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "Camera-driven car firmware that learns to steer online (qHebb, SOLAR)")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libc6 (>= 2.36), libstdc++6 (>= 12), libgcc-s1")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "can-utils")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${SOLAR_DEPLOY_DIR}/conffiles)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
