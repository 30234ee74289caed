# MPS2 AN385 (Cortex-M3) board support for the bare-metal build: start-up, semihosting, SysTick.
add_library(solar_mps2 STATIC src/startup.cpp src/semihosting.cpp)
add_library(solar::mps2 ALIAS solar_mps2)
target_include_directories(solar_mps2 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(solar_mps2 PRIVATE solar::warnings)
target_link_options(solar_mps2 INTERFACE -T${CMAKE_CURRENT_SOURCE_DIR}/mps2_an385.ld)
