# boards/host_sim: the simulator behind the HAL (host only: it renders with OpenCV).
add_library(solar_host_sim STATIC src/road.cpp src/scenario.cpp src/render.cpp src/vehicle.cpp
                                  src/teacher.cpp src/simulation.cpp src/map_view.cpp)
add_library(solar::host_sim ALIAS solar_host_sim)
target_include_directories(solar_host_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(solar_host_sim PUBLIC solar::hal solar::posix opencv_core
                      PRIVATE opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json
                              solar::warnings)
target_compile_definitions(solar_host_sim PRIVATE
  SOLAR_HOST_SIM_SCENARIO_DIR="${CMAKE_CURRENT_SOURCE_DIR}/scenarios")

# The suite's ground photographs: from Debian packages into the build, never committed
# (boards/host_sim/photos). Host-side scenarios name them "photo:etr/grass01.png".
set(SOLAR_PHOTOS_DIR ${CMAKE_BINARY_DIR}/photos)
add_custom_command(OUTPUT ${SOLAR_PHOTOS_DIR}/.stamp
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/photos/fetch-photos.sh ${SOLAR_PHOTOS_DIR}
  DEPENDS photos/fetch-photos.sh photos/photos.txt
  COMMENT "Ground photographs from Debian packages into ${SOLAR_PHOTOS_DIR}")
if(SOLAR_FUZZ)
  add_custom_target(photos DEPENDS ${SOLAR_PHOTOS_DIR}/.stamp)  # the fuzz targets read none
else()
  add_custom_target(photos ALL DEPENDS ${SOLAR_PHOTOS_DIR}/.stamp)
endif()
target_compile_definitions(solar_host_sim PRIVATE SOLAR_PHOTOS_DIR="${SOLAR_PHOTOS_DIR}")
