find_package(GTest REQUIRED)
include(GoogleTest)

# ground_add_test(NAME name SOURCES a.cpp ... [LIBS lib ...] [LABELS l ...] [TIMEOUT s] [SERIAL])
#   A GoogleTest executable, registered with CTest test by test. SERIAL: its tests run alone
#   (RUN_SERIAL), never beside another test of a parallel ctest.
# ground_add_test(NAME name COMMAND program arg ... [LABELS l ...] [TIMEOUT s])
#   A test that is one command (a plain C program built beside it, a script).
# The one way a test is added. TIMEOUT defaults to 120 s. Every test runs with
# GROUND_CONFIG_DIR=<source>/config: the binary has no compiled-in path to find it by.
function(ground_add_test)
  cmake_parse_arguments(T "SERIAL" "NAME;TIMEOUT" "SOURCES;COMMAND;LIBS;LABELS" ${ARGN})
  if(NOT T_NAME OR (NOT T_SOURCES AND NOT T_COMMAND) OR (T_SOURCES AND T_COMMAND))
    message(FATAL_ERROR "ground_add_test: NAME and either SOURCES or COMMAND are required")
  endif()
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 120)
  endif()
  set(T_SERIAL_PROPERTY "")
  if(T_SERIAL)
    set(T_SERIAL_PROPERTY RUN_SERIAL TRUE)
  endif()
  if(T_COMMAND)
    add_test(NAME ${T_NAME} COMMAND ${T_COMMAND})
    set_tests_properties(${T_NAME} PROPERTIES
                         ENVIRONMENT "GROUND_CONFIG_DIR=${PROJECT_SOURCE_DIR}/config"
                         TIMEOUT ${T_TIMEOUT} LABELS "${T_LABELS}" ${T_SERIAL_PROPERTY})
    return()
  endif()
  add_executable(${T_NAME} ${T_SOURCES})
  ground_glue_target(${T_NAME})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${T_NAME} PRIVATE
    GROUND_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GROUND_BINARY="$<TARGET_FILE:ground>")
  gtest_discover_tests(${T_NAME}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    PROPERTIES ENVIRONMENT "GROUND_CONFIG_DIR=${PROJECT_SOURCE_DIR}/config"
               TIMEOUT ${T_TIMEOUT} LABELS "${T_LABELS}" ${T_SERIAL_PROPERTY}
    DISCOVERY_TIMEOUT 30)
endfunction()

# Benchmarks (not run by ctest): tests/bench/*, built with Google Benchmark when found.
if(GROUND_BUILD_BENCH)
  find_package(benchmark QUIET)
endif()

add_subdirectory(support)
add_subdirectory(protocol)
add_subdirectory(firmware)
add_subdirectory(core)
add_subdirectory(log)
add_subdirectory(session)
add_subdirectory(io)
add_subdirectory(emu)
add_subdirectory(cli)
add_subdirectory(replay)
add_subdirectory(integration)
add_subdirectory(bench)
add_subdirectory(fuzz)
add_subdirectory(install)
add_subdirectory(mcap)
add_subdirectory(view)
