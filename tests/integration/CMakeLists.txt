# End-to-end tests of `ground tx` and `ground emu`: the real binary as separate processes over
# real pseudo-terminals (through the kernel tty layer), the in-process emulator, faults
# (corruption, a killed emulator, Ctrl-C, kill -9 of tx), bad input, and an independent peer
# written in Python from PROTOCOL.md alone. Label: integration. The whole set runs in well under
# 90 s on 2 cores (ctest -L integration -j2).
find_package(Python3 COMPONENTS Interpreter)

add_library(itest_support STATIC process.cpp itest.cpp log_util.cpp)
ground_glue_target(itest_support)
target_link_libraries(itest_support PUBLIC ground::core test_support GTest::gtest)
target_compile_definitions(itest_support PRIVATE
  GROUND_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  GROUND_BINARY="$<TARGET_FILE:ground>")
ground_cxx_target(itest_support)

ground_add_test(NAME test_integration_bad_input SOURCES test_tx_bad_input.cpp
  LIBS itest_support LABELS integration TIMEOUT 60)
ground_cxx_target(test_integration_bad_input)
add_dependencies(test_integration_bad_input ground)

# Two processes over a real pty, in real time (about 35 s of runs in all). SERIAL: several of
# these kill the emulator and let tx reopen its pty by path (/dev/pts/N) for seconds; the kernel
# gives a freed pty number to the next pty opened, so a pty test running beside them (this
# executable's or another's) had its emulator taken over by their reopening tx (seen in CI:
# "link reopened: handshake again" in one test, "busy: ... held by pid N (ground)" in three).
ground_add_test(NAME test_integration_pty SOURCES test_tx_pty.cpp
  LIBS itest_support ground::emu LABELS integration TIMEOUT 90 SERIAL)
ground_cxx_target(test_integration_pty)
add_dependencies(test_integration_pty ground)

# The independent peer (issue 3): Python 3, standard library only, from PROTOCOL.md alone,
# against `ground emu --pty` through the kernel.
if(Python3_Interpreter_FOUND)
  ground_add_test(NAME integration_python_peer
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/peer.py --ground $<TARGET_FILE:ground>
    LABELS integration TIMEOUT 60)
  # The run-log reader of the project's Python tools (tests/tools/glog.py) on a real log.
  ground_add_test(NAME tools_glog_reader
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/tools/test_glog.py --ground $<TARGET_FILE:ground>
    LABELS integration TIMEOUT 60)
else()
  message(WARNING "python3 not found: the independent-peer test integration_python_peer is not registered")
endif()

# `ground tx --emulate` runs (virtual time: fast) and the lossy-link proof of zero wrong frames.
ground_add_test(NAME test_integration_emulate SOURCES test_tx_emulate.cpp
  LIBS itest_support ground::emu LABELS integration TIMEOUT 60)
ground_cxx_target(test_integration_emulate)
add_dependencies(test_integration_emulate ground)

# Golden runs: fixed-seed emulated runs whose logs must stay byte-identical (refactors).
ground_add_test(NAME test_integration_golden SOURCES test_golden_run.cpp
  LIBS itest_support LABELS integration TIMEOUT 120)
ground_cxx_target(test_integration_golden)
add_dependencies(test_integration_golden ground)

# The bad-input table of issue 10 (one row per case, the real binary, the port held untouched).
# SERIAL: it checks that no byte reaches the pty it holds, and a pty's number is reused as soon
# as it is free: a test beside it whose emulator died leaves `ground tx` reopening that dead
# path for seconds, and if the table's pty got the number, that is the port reopened. Seen once
# in an ASan suite run at -j2 (bytes and a termios change on the held port from row 3 on); not
# reproduced in 14 runs of the table beside the whole ASan suite since; alone, it cannot happen.
ground_add_test(NAME test_integration_bad_input_table SOURCES test_bad_input_table.cpp
  LIBS itest_support LABELS integration TIMEOUT 120 SERIAL)
ground_cxx_target(test_integration_bad_input_table)
add_dependencies(test_integration_bad_input_table ground)

# `ground bench --monte-carlo` (jobs, shards, merge, bad arguments) and tx's told-parameter
# warning, with the real binary (in virtual time: a few seconds of runs).
ground_add_test(NAME test_integration_bench SOURCES test_bench_cli.cpp
  LIBS itest_support LABELS integration TIMEOUT 120)
ground_cxx_target(test_integration_bench)
add_dependencies(test_integration_bench ground)

# `--port auto` with the port scan pointed (GROUND_PORTS_ROOT) at a tree of symlinks to real ptys.
ground_add_test(NAME test_integration_port_auto SOURCES test_port_auto.cpp
  LIBS itest_support ground::emu LABELS integration cli TIMEOUT 60)
ground_cxx_target(test_integration_port_auto)
add_dependencies(test_integration_port_auto ground)

# `ground tune` (poor gains improved with a tiny budget, provenance, --jobs 1 = 2, bad arguments)
# with the real binary: about 20 runs in virtual time.
ground_add_test(NAME test_integration_tune SOURCES test_tune_cli.cpp
  LIBS itest_support LABELS integration TIMEOUT 120)
ground_cxx_target(test_integration_tune)
add_dependencies(test_integration_tune ground)
