# apps/drive/linux_car: solar-drive for the car computer (no OpenCV).
add_executable(solar-drive main.cpp)
target_link_libraries(solar-drive PRIVATE solar_selftest_checks solar::drive solar::cli11
                      solar::warnings)
install(TARGETS solar-drive RUNTIME DESTINATION bin)
