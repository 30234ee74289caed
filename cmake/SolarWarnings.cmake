# Warning flags for solar's own targets (never for third-party code): link solar::warnings.
add_library(solar_warnings INTERFACE)
add_library(solar::warnings ALIAS solar_warnings)
target_compile_options(solar_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow -Wnon-virtual-dtor
  -Wold-style-cast -Wcast-align -Woverloaded-virtual -Wdouble-promotion
  -Wimplicit-fallthrough)
# Clang (the fuzz build) also flags every exact float -> double assignment, which GCC (every
# other build) does not: the promotions GCC warns about are caught there.
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  target_compile_options(solar_warnings INTERFACE -Wno-double-promotion)
endif()
if(SOLAR_WERROR)
  target_compile_options(solar_warnings INTERFACE -Werror)
endif()
