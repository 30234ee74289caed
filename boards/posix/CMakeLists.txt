# boards/posix: POSIX implementations every Linux board uses (file storage, ...). No OpenCV.
find_package(Threads REQUIRED)
add_library(solar_posix STATIC src/storage_file.cpp src/watchdog_linux.cpp)
add_library(solar::posix ALIAS solar_posix)
target_include_directories(solar_posix PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(solar_posix PUBLIC solar::hal Threads::Threads PRIVATE solar::warnings)
