# The bare-metal programs (preset mcu): golden vectors and a small learner on a Cortex-M3, in
# fixed point and in soft float, each with a map file (tests/mcu checks that malloc is absent).
foreach(variant fixed float)
  set(target solar-mcu-${variant})
  add_executable(${target} main.cpp ${PROJECT_SOURCE_DIR}/apps/selftest/golden.cpp)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                               ${PROJECT_SOURCE_DIR}/apps/selftest)
  target_link_libraries(${target} PRIVATE solar::core solar::mps2 solar::warnings)
  target_link_options(${target} PRIVATE -Wl,-Map=${CMAKE_BINARY_DIR}/bin/${target}.map)
  if(variant STREQUAL "fixed")
    target_compile_definitions(${target} PRIVATE SOLAR_MCU_FIXED)
  endif()
endforeach()
