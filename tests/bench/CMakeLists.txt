# Benchmarks: built, never run by ctest. Run them by hand, e.g.
#   cmake --build build --target benchmarks && build/tests/bench/bench_codec
#
# ground_add_bench(NAME name SOURCES a.cpp ... [LIBS lib ...] [PLAIN])
#   A Google Benchmark executable (linked with benchmark::benchmark_main), skipped with a
#   message when Google Benchmark is not found or GROUND_BUILD_BENCH is OFF. PLAIN builds
#   an ordinary program with its own main() (one that prints a table) without Google
#   Benchmark. Every benchmark is added to the `benchmarks` target.
if(NOT TARGET benchmarks)
  add_custom_target(benchmarks)
endif()

function(ground_add_bench)
  cmake_parse_arguments(B "PLAIN" "NAME" "SOURCES;LIBS" ${ARGN})
  if(NOT B_NAME OR NOT B_SOURCES)
    message(FATAL_ERROR "ground_add_bench: NAME and SOURCES are required")
  endif()
  if(NOT GROUND_BUILD_BENCH)
    return()
  endif()
  if(NOT B_PLAIN AND NOT benchmark_FOUND)
    message(STATUS "Google Benchmark not found: benchmark ${B_NAME} skipped")
    return()
  endif()
  add_executable(${B_NAME} ${B_SOURCES})
  target_link_libraries(${B_NAME} PRIVATE ${B_LIBS})
  if(NOT B_PLAIN)
    target_link_libraries(${B_NAME} PRIVATE benchmark::benchmark_main)
  endif()
  ground_cxx_target(${B_NAME})
  add_dependencies(benchmarks ${B_NAME})
endfunction()

ground_add_bench(NAME bench_codec SOURCES bench_codec.cpp LIBS ground::core ground::robotlink)
ground_add_bench(NAME bench_plant SOURCES bench_plant.cpp LIBS ground::core test_support)
ground_add_bench(NAME bench_emulator SOURCES bench_emulator.cpp LIBS ground::emu ground::core PLAIN)
if(TARGET bench_emulator)
  target_compile_definitions(bench_emulator PRIVATE GROUND_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
ground_add_bench(NAME bench_replay SOURCES bench_replay.cpp LIBS ground::core ground::robotlink PLAIN)
# Real-time figures over a pty against `ground emu --pty`: setpoint send-schedule jitter and
# ground-side processing latency per telemetry frame (run by hand: build/tests/bench/bench_realtime).
ground_add_bench(NAME bench_realtime SOURCES bench_realtime.cpp LIBS ground::io ground::core PLAIN)
if(TARGET bench_realtime)
  target_compile_definitions(bench_realtime PRIVATE GROUND_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                    GROUND_BINARY="$<TARGET_FILE:ground>")
  add_dependencies(bench_realtime ground)
endif()
