# Host-only programs: the `solar` CLI, the plotting they share, and the benchmarks.
add_library(solar_plot STATIC plot/plot.cpp)
target_include_directories(solar_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(solar_plot PUBLIC opencv_core PRIVATE opencv_imgproc opencv_imgcodecs fmt::fmt
                                                             solar::warnings)

add_executable(solar solar/main.cpp solar/channels_cmd.cpp solar/sim_cmd.cpp
                     solar/experiment_cmd.cpp solar/replay_cmd.cpp solar/fxcompare_cmd.cpp
                     solar/log_reader.cpp solar/dataset.cpp solar/peers_cmd.cpp
                     solar/track_cmd.cpp solar/track_sequences.cpp)
# The CNN peer of `solar bench peers` (Debian's libtorch-dev), in its own library so that only it
# compiles against torch's headers; a build without libtorch reports the CNN absent.
if(SOLAR_WITH_TORCH)
  find_package(Torch REQUIRED)
  add_library(solar_cnn_peer STATIC solar/cnn_peer.cpp)
  target_link_libraries(solar_cnn_peer PRIVATE torch fmt::fmt solar::warnings)
else()
  add_library(solar_cnn_peer STATIC solar/cnn_peer_absent.cpp)
endif()
target_link_libraries(solar PRIVATE solar_cnn_peer)
# What `solar fxcompare` counts instructions on under callgrind: core alone, none of OpenCV's
# libraries (valgrind would run their start-up code too).
add_executable(solar-fx-kernel solar/fx_kernel_main.cpp)
target_link_libraries(solar-fx-kernel PRIVATE solar::drive solar::warnings)
add_dependencies(solar solar-fx-kernel)
target_link_libraries(solar PRIVATE solar::core solar::drive solar::host_sim solar_drive_host_sim opencv_ml opencv_videoio opencv_video opencv_tracking opencv_imgproc opencv_imgcodecs solar_plot CLI11::CLI11 nlohmann_json::nlohmann_json
                                    fmt::fmt solar::warnings)
# `solar channels` maps run-time channel counts and layouts onto core's compile-time types (21
# counts x 3 layouts). In any sanitized build (the host-asan preset) that one file is compiled
# unoptimised: 213 -> 85 s to build it, and its tests still take seconds. (The rest of the CLI
# stays at -O1: unoptimised, the experiment tests took 508 s instead of 90.)
if(SOLAR_SANITIZE)
  set_source_files_properties(solar/channels_cmd.cpp PROPERTIES COMPILE_OPTIONS -O0)
endif()

# No test runs the benchmarks: a build that only tests (host-asan) leaves them out.
if(SOLAR_BUILD_BENCHMARKS)
  add_executable(solar-bench-core bench/bench_core.cpp bench/bench_learn.cpp bench/bench_track.cpp)
  target_link_libraries(solar-bench-core PRIVATE solar::core benchmark::benchmark solar::warnings)
  target_include_directories(solar-bench-core PRIVATE ${PROJECT_SOURCE_DIR}/apps/selftest)  # track_probe

  add_executable(solar-bench-sim bench/bench_sim.cpp)
  target_link_libraries(solar-bench-sim PRIVATE solar::host_sim benchmark::benchmark
                        solar::warnings)

  add_executable(solar-bench-drive bench/bench_drive.cpp)
  target_link_libraries(solar-bench-drive PRIVATE solar::drive solar::host_sim benchmark::benchmark
                        solar::warnings)
  target_include_directories(solar-bench-drive PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # car_learner
endif()
