cmake_minimum_required(VERSION 3.25)
project(ground VERSION 0.1.0 DESCRIPTION "Ground station for a two-wheeled robot with a nonlinear H2 tracking law"
        LANGUAGES C CXX)

option(GROUND_WERROR "Treat warnings as errors" OFF)
option(GROUND_BUILD_TESTS "Build the tests" ON)
option(GROUND_BUILD_BENCH "Build the benchmarks (needs Google Benchmark)" ON)
option(GROUND_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# ccache, when installed, for rebuilds (GROUND_CCACHE=OFF to build without it).
option(GROUND_CCACHE "Compile through ccache when it is installed" ON)
find_program(GROUND_CCACHE_PROGRAM ccache)
# Precompiled headers: the heavy header-only libraries a target's units all include, compiled
# once per target (CLI11 alone costs ~11 s a unit). GROUND_PCH=OFF builds without them.
option(GROUND_PCH "Precompile the heavy third-party headers (CLI11, nlohmann/json, Asio)" ON)
if(GROUND_CCACHE AND GROUND_CCACHE_PROGRAM)
  # ccache caches a unit built with a precompiled header only with this sloppiness.
  set(ground_ccache env CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
      ${GROUND_CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${ground_ccache})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${ground_ccache})
endif()
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# Warnings: one place. -Wconversion for the C code (protocol/ and src/firmware/), which must
# stay clean for a 16-bit target.
set(GROUND_CXX_WARNINGS -Wall -Wextra -Wpedantic)
set(GROUND_C_WARNINGS -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wdouble-promotion -Wshadow)
if(GROUND_WERROR)
  list(APPEND GROUND_CXX_WARNINGS -Werror)
  list(APPEND GROUND_C_WARNINGS -Werror)
endif()

find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED)                 # Boost::headers (Asio)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)       # Eigen3::Eigen
find_package(fmt REQUIRED)                        # fmt::fmt
find_package(CLI11 REQUIRED)                      # CLI11::CLI11
find_package(nlohmann_json 3.10 REQUIRED)         # nlohmann_json::nlohmann_json
find_package(spdlog 1.9 REQUIRED)                 # spdlog::spdlog (ground::diag; Debian's uses fmt::fmt)
find_package(Ceres 2.0 REQUIRED)                  # Ceres::ceres (ground::ident: identify, calibrate)
# ground tune's optimiser, NLopt's C++ library (Debian libnlopt-cxx-dev). By pkg-config: its CMake
# package has the name of the C library's (libnlopt-dev, NLopt::nlopt), which find_package finds
# first. PkgConfig::NLOPT_CXX
find_package(PkgConfig REQUIRED)
pkg_check_modules(NLOPT_CXX REQUIRED IMPORTED_TARGET nlopt_cxx>=2.7)
# zstd: the MCAP export's chunk compression (libzstd-dev), linked into the ground binary only.
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd>=1.4)

# ground::libm: the C maths library, where the toolchain has it apart from libc.
add_library(ground_libm INTERFACE)
add_library(ground::libm ALIAS ground_libm)
find_library(GROUND_LIBM m)
if(GROUND_LIBM)
  target_link_libraries(ground_libm INTERFACE ${GROUND_LIBM})
endif()

# ground_c_target(target): C99, freestanding-friendly warnings.
function(ground_c_target target)
  target_compile_options(${target} PRIVATE ${GROUND_C_WARNINGS})
  set_target_properties(${target} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
endfunction()

# ground_cxx_target(target): C++20 with the project's warnings.
function(ground_cxx_target target)
  target_compile_options(${target} PRIVATE ${GROUND_CXX_WARNINGS})
  target_compile_features(${target} PUBLIC cxx_std_20)
endfunction()

# Extra flags for the test executables, glue rather than the code under test. The sanitizer
# build sets -O0 here: those units build ~40 % faster than at its -O1. Not for the `ground`
# executable: the inline functions its units share with the libraries (Eigen's, the standard
# library's) are kept once at link time, from whichever object comes first, so an -O0 unit slows
# the libraries' code too (the checks of a 200-lap circle took 38 s instead of a few).
set(GROUND_GLUE_FLAGS "" CACHE STRING "Extra compile flags for the test executables (e.g. -O0)")
function(ground_glue_target target)
  target_compile_options(${target} PRIVATE ${GROUND_GLUE_FLAGS})
endfunction()

# ground_precompile(target header...): those headers precompiled for the target's C++ units
# (when GROUND_PCH is on), for a target of C++ units only, with many units that all include them: a
# precompiled header costs about one unit's build and pays back in each unit after it.
function(ground_precompile target)
  if(NOT GROUND_PCH)
    return()
  endif()
  target_precompile_headers(${target} PRIVATE ${ARGN})  # (a C++-only target)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    # Without the timestamp in it, a rebuilt header is hashed by content (ccache).
    target_compile_options(${target} PRIVATE "SHELL:-Xclang -fno-pch-timestamp")
  endif()
endfunction()

# ground_library(name ALIAS ns::name SOURCES ... DEPS ...): a static C++ library with public
# headers in include/, linked by everything as its namespaced ALIAS (ground::core, ...).
function(ground_library name)
  cmake_parse_arguments(L "" "ALIAS" "SOURCES;DEPS" ${ARGN})
  if(NOT L_ALIAS OR NOT L_SOURCES)
    message(FATAL_ERROR "ground_library(${name}): ALIAS and SOURCES are required")
  endif()
  add_library(${name} STATIC ${L_SOURCES})
  add_library(${L_ALIAS} ALIAS ${name})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
  target_link_libraries(${name} PUBLIC ${L_DEPS})
  ground_cxx_target(${name})
endfunction()

# ground/version.hpp, generated from the project version.
configure_file(${PROJECT_SOURCE_DIR}/include/ground/version.hpp.in
               ${PROJECT_BINARY_DIR}/generated/ground/version.hpp @ONLY)
add_library(ground_version INTERFACE)
add_library(ground::version ALIAS ground_version)
target_include_directories(ground_version INTERFACE $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>)

# The library graph (each arrow: "links"; no cycles):
#   ground::robotlink (C99 codec)  <-  ground::firmware (C99)
#   ground::core (pure C++)        ->  ground::robotlink
#   ground::emu  (plant, firmware on its HAL, in-process run)  ->  ground::core, ground::firmware
#   ground::io   (Asio transports, executor, session driver, log writer)  ->  ground::core
#   ground::emu_rt (the emulator served in real time on a link)  ->  ground::emu, ground::io
#   ground::diag (diagnostics: ground/diag.hpp over spdlog)  <-  ground::io, the CLI
#   ground::ident (identify, calibrate: Ceres Solver)  ->  ground::core
#   ground (the CLI)  ->  ground::io, ground::emu_rt, ground::emu, ground::ident, ground::core,
#                         ground::diag
add_subdirectory(protocol)        # ground::robotlink: C99 wire codec
add_subdirectory(src/firmware)    # ground::firmware: C99 robot program
add_subdirectory(src/core)        # ground::core: pure C++
add_subdirectory(src/diag)        # ground::diag: diagnostics through spdlog
add_subdirectory(src/emu)         # ground::emu: plant + firmware + link impairments
add_subdirectory(src/io)          # ground::io: Asio transports, executor, driver, log writer
add_subdirectory(src/emu_rt)      # ground::emu_rt: the real-time emulator server
add_subdirectory(src/ident)       # ground::ident: model identification (Ceres Solver)
add_subdirectory(src/cli)         # the ground executable
include(scripts/cmake/GroundInstall.cmake) # install(), find_package(ground), CPack DEB

if(GROUND_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
