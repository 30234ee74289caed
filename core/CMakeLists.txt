# core: the learner's numerics. Header-only, C++ standard library and Eigen only, no I/O.
add_library(solar_numeric INTERFACE)
add_library(solar::numeric ALIAS solar_numeric)
target_include_directories(solar_numeric INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/numeric/include)
target_compile_features(solar_numeric INTERFACE cxx_std_20)

add_library(solar_channels INTERFACE)
add_library(solar::channels ALIAS solar_channels)
target_include_directories(solar_channels INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/channels/include)
target_link_libraries(solar_channels INTERFACE solar::numeric Eigen3::Eigen)

add_library(solar_learn INTERFACE)
add_library(solar::learn ALIAS solar_learn)
target_include_directories(solar_learn INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/learn/include)
target_link_libraries(solar_learn INTERFACE solar::channels)

add_library(solar_core INTERFACE)
add_library(solar::core ALIAS solar_core)
target_link_libraries(solar_core INTERFACE solar::channels solar::learn solar::features solar::track)

add_library(solar_features INTERFACE)
add_library(solar::features ALIAS solar_features)
target_include_directories(solar_features INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/features/include)
target_link_libraries(solar_features INTERFACE solar::learn)

add_library(solar_track INTERFACE)
add_library(solar::track ALIAS solar_track)
target_include_directories(solar_track INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/track/include)
target_link_libraries(solar_track INTERFACE solar::features)
