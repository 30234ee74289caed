solar_add_gtest(NAME test_cli
  SOURCES test_cli.cpp
  LIBS nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs opencv_imgproc solar::host_sim
  LABELS unit)
target_compile_definitions(test_cli PRIVATE SOLAR_CLI="$<TARGET_FILE:solar>")
add_dependencies(test_cli solar)

# The CLI's long runs (label sim) are tested in host; under the sanitizers its text input is
# fuzzed (tests/fuzz) and its unit tests run.
if(NOT SOLAR_SANITIZE)
solar_add_gtest(NAME test_experiments
  SOURCES test_experiments.cpp
  LIBS nlohmann_json::nlohmann_json
  LABELS sim)
target_compile_definitions(test_experiments PRIVATE SOLAR_CLI="$<TARGET_FILE:solar>")
add_dependencies(test_experiments solar)
if(TARGET solar-drive-fixed)
  add_dependencies(test_experiments solar-drive-fixed)
endif()
endif()

# `solar bench peers --tiny`: every peer's code path, the CNN's included (label sim: about a
# minute and a half). Only where the CLI has its CNN (not the sanitized build: no libtorch there).
if(SOLAR_WITH_TORCH)
  solar_add_gtest(NAME test_peers
    SOURCES test_peers.cpp
    LIBS nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs
    LABELS sim)
  target_compile_definitions(test_peers PRIVATE SOLAR_CLI="$<TARGET_FILE:solar>")
  target_include_directories(test_peers PRIVATE ${PROJECT_SOURCE_DIR}/tools)
  add_dependencies(test_peers solar)
endif()

# `solar bench track --tiny` (every tracker on 20 frames of each sequence) and `solar track`
# (label sim: about 25 s).
if(NOT SOLAR_SANITIZE)
  solar_add_gtest(NAME test_track_cli
    SOURCES test_track.cpp
    LIBS nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs opencv_videoio
    LABELS sim)
  target_compile_definitions(test_track_cli PRIVATE SOLAR_CLI="$<TARGET_FILE:solar>")
  add_dependencies(test_track_cli solar photos)
endif()

# VOT's supervised protocol of `solar bench track` with a scripted tracker.
solar_add_gtest(NAME test_vot
  SOURCES test_vot.cpp
  LIBS opencv_core solar::track
  LABELS unit)
target_include_directories(test_vot PRIVATE ${PROJECT_SOURCE_DIR}/tools)
