# libFuzzer targets, one per input surface (README "How solar is tested"). Each is a ctest test
# `fuzz.NAME` (label fuzz): a bounded run from its seed corpus (corpus/NAME, read only; what it
# finds goes to the build's fuzz-corpus/NAME), with its dictionary where it has one, plus
# `fuzz.NAME.regressions` replaying every input that once crashed it (regressions/NAME). The long
# run is tools/fuzz-long.sh.
set(SOLAR_FUZZ_RUNS 20000 CACHE STRING "Executions per fuzz target in a ctest run")
set(SOLAR_FUZZ_SECONDS 25 CACHE STRING "... and at most this long")

function(solar_add_fuzz)
  cmake_parse_arguments(F "" "NAME;MAX_LEN;RUNS" "SOURCES;LIBS" ${ARGN})
  add_executable(${F_NAME} ${F_SOURCES})
  target_link_libraries(${F_NAME} PRIVATE ${F_LIBS} solar::warnings)
  target_link_options(${F_NAME} PRIVATE -fsanitize=fuzzer)
  target_include_directories(${F_NAME} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                               ${PROJECT_SOURCE_DIR}/tools)
  set(work ${CMAKE_BINARY_DIR}/fuzz-corpus/${F_NAME})
  file(MAKE_DIRECTORY ${work})
  set(dict ${CMAKE_CURRENT_SOURCE_DIR}/dict/${F_NAME}.dict)
  set(dict_arg "")
  if(EXISTS ${dict})
    set(dict_arg -dict=${dict})
  endif()
  if(NOT F_RUNS)
    set(F_RUNS ${SOLAR_FUZZ_RUNS})
  endif()
  add_test(NAME fuzz.${F_NAME}
           COMMAND ${F_NAME} -seed=1 -runs=${F_RUNS} -max_total_time=${SOLAR_FUZZ_SECONDS}
                   -max_len=${F_MAX_LEN} -timeout=10 -rss_limit_mb=2048 -print_final_stats=1
                   ${dict_arg} ${work} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${F_NAME})
  set_tests_properties(fuzz.${F_NAME} PROPERTIES LABELS fuzz)
  file(GLOB crashes ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${F_NAME}/*)
  if(crashes)
    add_test(NAME fuzz.${F_NAME}.regressions COMMAND ${F_NAME} ${crashes})
    set_tests_properties(fuzz.${F_NAME}.regressions PROPERTIES LABELS fuzz)
  endif()
endfunction()

solar_add_fuzz(NAME fuzz_can SOURCES fuzz_can.cpp MAX_LEN 4096
               LIBS solar::drive solar::linux_car)
set(unobserved -fsanitize-coverage-ignorelist=${CMAKE_CURRENT_SOURCE_DIR}/learner_not_covered.txt)
target_compile_options(fuzz_can PRIVATE ${unobserved})
solar_add_fuzz(NAME fuzz_model SOURCES fuzz_model.cpp MAX_LEN 8192
               LIBS solar::drive)
solar_add_fuzz(NAME fuzz_drive_log SOURCES fuzz_drive_log.cpp ${PROJECT_SOURCE_DIR}/tools/solar/log_reader.cpp
               MAX_LEN 16384 LIBS solar::drive fmt::fmt)
solar_add_fuzz(NAME fuzz_car_config SOURCES fuzz_car_config.cpp MAX_LEN 8192
               LIBS solar::linux_car)
solar_add_fuzz(NAME fuzz_scenario SOURCES fuzz_scenario.cpp MAX_LEN 8192
               LIBS solar::host_sim)
solar_add_fuzz(NAME fuzz_channel_lines SOURCES fuzz_channel_lines.cpp MAX_LEN 4096
               LIBS solar::channels nlohmann_json::nlohmann_json fmt::fmt)
solar_add_fuzz(NAME fuzz_v4l2_frame SOURCES fuzz_v4l2_frame.cpp MAX_LEN 65536
               LIBS solar::drive solar::linux_car)
target_compile_options(fuzz_v4l2_frame PRIVATE ${unobserved})
