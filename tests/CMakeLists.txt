find_package(GTest REQUIRED)
include(GoogleTest)

# ground_add_test(NAME name SOURCES a.cpp ... [LIBS lib ...] [LABELS l ...])
# One GoogleTest executable, registered with CTest test by test.
function(ground_add_test)
  cmake_parse_arguments(T "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${T_NAME} PRIVATE
    GROUND_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GROUND_BINARY="$<TARGET_FILE:ground>")
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 120)
  endif()
  gtest_discover_tests(${T_NAME}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    PROPERTIES TIMEOUT ${T_TIMEOUT} LABELS "${T_LABELS}"
    DISCOVERY_TIMEOUT 30)
endfunction()

# Benchmarks (not run by ctest): tests/bench/*, built with Google Benchmark when found.
if(GROUND_BUILD_BENCH)
  find_package(benchmark QUIET)
endif()

foreach(dir support protocol firmware core log session io emu cli replay integration bench fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
