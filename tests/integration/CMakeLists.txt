# End-to-end tests of `ground tx` and `ground emu`: the real binary as separate processes over
# real pseudo-terminals (through the kernel tty layer), the in-process emulator, faults
# (corruption, a killed emulator, Ctrl-C, kill -9 of tx), bad input, and an independent peer
# written in Python from PROTOCOL.md alone. Label: integration. The whole set runs in well under
# 90 s on 2 cores (ctest -L integration -j2).
find_package(Python3 COMPONENTS Interpreter)

add_library(itest_support STATIC process.cpp itest.cpp log_util.cpp)
target_link_libraries(itest_support PUBLIC ground_core GTest::gtest)
target_compile_definitions(itest_support PRIVATE
  GROUND_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  GROUND_BINARY="$<TARGET_FILE:ground>")
ground_cxx_target(itest_support)

ground_add_test(NAME test_integration_bad_input SOURCES test_tx_bad_input.cpp
  LIBS itest_support LABELS integration TIMEOUT 60)
ground_cxx_target(test_integration_bad_input)
add_dependencies(test_integration_bad_input ground)
