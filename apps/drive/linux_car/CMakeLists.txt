# apps/drive/linux_car: solar-drive for the car computer (no OpenCV).
add_executable(solar-drive main.cpp)
target_link_libraries(solar-drive PRIVATE solar_selftest_checks solar::drive solar::cli11
                      solar::warnings)
install(TARGETS solar-drive RUNTIME DESTINATION bin)

# The same program with the fixed-point learner (config.hpp's SOLAR_FIXED_LEARNER): features and
# learner in q16_16, its model files marked so. Built beside it, not packaged.
add_executable(solar-drive-fixed main.cpp)
target_compile_definitions(solar-drive-fixed PRIVATE SOLAR_FIXED_LEARNER)
target_link_libraries(solar-drive-fixed PRIVATE solar_selftest_checks solar::drive solar::cli11
                      solar::warnings)
