# apps/drive/host_sim: the road follower's session runner and main on the simulated car.
add_library(solar_drive_host_sim STATIC session.cpp)
target_include_directories(solar_drive_host_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# Eigen's run-time malloc check (Eigen::internal::set_is_malloc_allowed), for the no-allocation
# test; defined for every user of the loop so that all compile the same inline Eigen code.
target_compile_definitions(solar_drive_host_sim PUBLIC EIGEN_RUNTIME_NO_MALLOC)
target_link_libraries(solar_drive_host_sim PUBLIC solar::drive solar::host_sim opencv_core
                      PRIVATE opencv_imgproc solar::warnings)

add_executable(solar-drive main.cpp)
target_link_libraries(solar-drive PRIVATE solar_drive_host_sim solar_plot CLI11::CLI11
                      nlohmann_json::nlohmann_json fmt::fmt opencv_imgproc solar::warnings)

# The same firmware with the fixed-point learner (config.hpp: SOLAR_FIXED_LEARNER): its own
# session library and main, compiled apart (the learner's type differs: one program must not see
# two definitions of drive::Brain), for test_drive_fixed (also under the sanitizers) and solar
# fxcompare (whose closed-loop test runs in host only: no solar-drive-fixed in host-asan).
add_library(solar_drive_host_sim_fixed STATIC session.cpp)
target_include_directories(solar_drive_host_sim_fixed PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(solar_drive_host_sim_fixed PUBLIC SOLAR_FIXED_LEARNER
                           EIGEN_RUNTIME_NO_MALLOC)
target_link_libraries(solar_drive_host_sim_fixed PUBLIC solar::drive solar::host_sim opencv_core
                      PRIVATE opencv_imgproc solar::warnings)
if(SOLAR_SANITIZE)
  return()
endif()
add_executable(solar-drive-fixed main.cpp)
target_link_libraries(solar-drive-fixed PRIVATE solar_drive_host_sim_fixed solar_plot CLI11::CLI11
                      nlohmann_json::nlohmann_json fmt::fmt opencv_imgproc solar::warnings)
