# apps/drive/linux_car: solar-drive for the car computer (no OpenCV).
add_executable(solar-drive main.cpp)
target_link_libraries(solar-drive PRIVATE solar_selftest_checks solar::drive solar::cli11
                      solar::warnings)
install(TARGETS solar-drive RUNTIME DESTINATION bin)

# The same program with the fixed-point learner (config.hpp's SOLAR_FIXED_LEARNER, which the
# fixed checks library passes on): features and learner in q16_16, its model files marked so.
# Built beside it, not packaged.
add_executable(solar-drive-fixed main.cpp)
target_link_libraries(solar-drive-fixed PRIVATE solar_selftest_checks_fixed solar::drive
                      solar::cli11 solar::warnings)
