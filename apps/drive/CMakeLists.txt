# apps/drive: the road follower. Header-only loop (core + hal), one main per board.
add_library(solar_drive_protocol INTERFACE)
add_library(solar::drive_protocol ALIAS solar_drive_protocol)
target_include_directories(solar_drive_protocol INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(solar_drive_protocol INTERFACE solar::hal)
set(SOLAR_DBC_FILE ${CMAKE_CURRENT_SOURCE_DIR}/solar.dbc CACHE INTERNAL "the drive app's DBC")

add_library(solar_drive INTERFACE)
add_library(solar::drive ALIAS solar_drive)
target_link_libraries(solar_drive INTERFACE solar::drive_protocol solar::core)

# The main for the board being built; host_sim needs the host tools' libraries (OpenCV).
if(SOLAR_FUZZ)
  # tests/fuzz uses the headers only.
elseif(SOLAR_BOARD STREQUAL "host_sim" AND SOLAR_BUILD_TOOLS)
  add_subdirectory(host_sim)
elseif(SOLAR_BOARD STREQUAL "linux_car")
  add_subdirectory(linux_car)
endif()
