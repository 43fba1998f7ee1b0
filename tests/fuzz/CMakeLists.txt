# libFuzzer targets: only with -DGROUND_BUILD_FUZZ=ON and clang.
#   cmake --preset asan && cmake --build build-asan --target fuzz_all   (clang; or scripts/fuzz)
#   build-asan/tests/fuzz/fuzz_decoder -max_total_time=60 build-asan/tests/fuzz/corpus
# The codec sources are compiled into the target (not linked from robotlink) so that they
# carry the fuzzer's coverage instrumentation; that is the one exception to "link the library".
if(NOT GROUND_BUILD_FUZZ)
  return()
endif()
# The sanitizers the targets are built with (the libraries' come from the preset's flags): the
# `asan` preset's ASan + UBSan, or the `fuzz` preset's UBSan alone (long campaigns, ~2x faster).
set(GROUND_FUZZ_SANITIZE "address,undefined" CACHE STRING "sanitizers of the libFuzzer targets")
if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
  message(STATUS "GROUND_BUILD_FUZZ: C compiler is ${CMAKE_C_COMPILER_ID}, not clang: fuzz targets skipped")
  return()
endif()

add_executable(fuzz_decoder fuzz_decoder.c ${GROUND_ROBOTLINK_SOURCES})
target_include_directories(fuzz_decoder PRIVATE ${PROJECT_SOURCE_DIR}/protocol/include)
target_compile_options(fuzz_decoder PRIVATE -fsanitize=fuzzer,${GROUND_FUZZ_SANITIZE}
                       -fno-sanitize-recover=undefined)
target_link_options(fuzz_decoder PRIVATE -fsanitize=fuzzer,${GROUND_FUZZ_SANITIZE})
ground_c_target(fuzz_decoder)

# Seed corpus from the golden vector frames: `cmake --build <dir> --target fuzz_corpus`
# writes <dir>/tests/fuzz/corpus (COBS and the CRC are hard to find from scratch).
add_executable(fuzz_make_corpus make_corpus.c)
set(FUZZ_CORPUS ${CMAKE_CURRENT_BINARY_DIR}/corpus)
add_custom_target(fuzz_corpus
  COMMAND ${CMAKE_COMMAND} -E make_directory ${FUZZ_CORPUS}
  COMMAND fuzz_make_corpus ${FUZZ_CORPUS} ${GROUND_PROTOCOL_VECTORS}
  DEPENDS fuzz_make_corpus fuzz_decoder
  COMMENT "fuzz seed corpus in ${FUZZ_CORPUS}")

# C++ targets over the core (and the emulator's scenario loader). In the `asan` preset every
# library is compiled with -fsanitize=fuzzer-no-link (coverage) and ASan+UBSan, so linking
# ground::core gives instrumented code; each target adds the libFuzzer main.
#   cmake --preset asan && cmake --build build-asan --target fuzz_all
#   scripts/fuzz [seconds | -runs=N]      (seed corpora in tests/fuzz/corpus/<target>/)
set(GROUND_FUZZ_TARGETS fuzz_decoder)
foreach(t fuzz_runlog fuzz_config fuzz_waypoints fuzz_session)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE ground::core ground::emu)
  target_compile_definitions(${t} PRIVATE GROUND_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(${t} PRIVATE -fsanitize=fuzzer,${GROUND_FUZZ_SANITIZE}
                         -fno-sanitize-recover=undefined)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer,${GROUND_FUZZ_SANITIZE})
  ground_cxx_target(${t})
  list(APPEND GROUND_FUZZ_TARGETS ${t})
endforeach()
add_custom_target(fuzz_all DEPENDS ${GROUND_FUZZ_TARGETS})

# The seeds that replay whole runs still complete one (tests/fuzz/check_seeds.sh).
add_test(NAME fuzz_session_seeds_complete_a_run
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_seeds.sh $<TARGET_FILE:fuzz_session>
                 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/fuzz_session
                 nominal_compact lossy_compact outage_compact outage)
