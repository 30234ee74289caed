# The instruction set a native x86-64 build compiles for. A native build runs where it is built
# (its tests, the simulator, the benchmarks), so by default it uses that machine's vector units,
# as libtorch and OpenCV choose theirs at run time: x86-64-v3 (AVX2, FMA: a float packet of 8,
# so a steering column of 15 channels is two packets, not four) when /proc/cpuinfo lists all of
# that level's features, the x86-64 baseline (SSE2) otherwise. SOLAR_HOST_ISA=baseline builds
# for any x86-64 (a binary to copy to another machine); any other value is passed as -march.
# Cross builds (aarch64: NEON; the Cortex-M3) are left alone.
set(SOLAR_HOST_ISA "auto" CACHE STRING
    "x86-64 level of a native build: auto (x86-64-v3 if this machine has it), baseline, or -march")
if(CMAKE_CROSSCOMPILING OR NOT CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$")
  return()
endif()
set(_solar_isa "${SOLAR_HOST_ISA}")
if(_solar_isa STREQUAL "auto")
  set(_solar_isa baseline)
  if(EXISTS /proc/cpuinfo)
    file(STRINGS /proc/cpuinfo _solar_flags REGEX "^flags" LIMIT_COUNT 1)
    set(_solar_isa x86-64-v3)
    # x86-64-v3's own features as the kernel names them (v2's come with any CPU that has these),
    # but LZCNT: a virtual machine may not list it (abm) and still have it, as every CPU with
    # AVX2 does.
    foreach(_f avx avx2 bmi1 bmi2 f16c fma movbe xsave)
      if(NOT " ${_solar_flags} " MATCHES " ${_f} ")
        set(_solar_isa baseline)
      endif()
    endforeach()
  endif()
endif()
set_property(CACHE SOLAR_HOST_ISA PROPERTY STRINGS auto baseline x86-64-v2 x86-64-v3 native)
if(NOT _solar_isa STREQUAL "baseline")
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=${_solar_isa} SOLAR_HOST_ISA_WORKS_${_solar_isa})
  if(NOT SOLAR_HOST_ISA_WORKS_${_solar_isa})
    message(FATAL_ERROR "SOLAR_HOST_ISA=${SOLAR_HOST_ISA}: the compiler refuses -march=${_solar_isa}")
  endif()
  add_compile_options(-march=${_solar_isa})
endif()
message(STATUS "solar: instruction set ${_solar_isa} (SOLAR_HOST_ISA=${SOLAR_HOST_ISA})")
