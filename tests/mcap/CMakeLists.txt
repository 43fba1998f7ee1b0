# MCAP export read back by an independent reader: @mcap/core (npm) under node, installed by
# scripts/setup into build/npm. A nominal run and a lossy link (CRC errors, lost frames,
# resent samples) and a real-time run over a real pty to `ground emu --pty` (host clock), each written during the run by `ground tx --mcap` and exported from its log
# by `ground replay --mcap` (the same bytes).
find_program(GROUND_NODE node)
# Where scripts/setup installed @mcap/core: this build's npm/ (the asan preset points at build/'s).
set(GROUND_NPM_DIR ${PROJECT_BINARY_DIR}/npm CACHE PATH "npm prefix holding @mcap/core")
if(NOT GROUND_NODE)
  message(WARNING "node not found: the MCAP reader tests are not registered (scripts/setup)")
  return()
endif()
foreach(scenario nominal lossy pty)
  ground_add_test(NAME mcap_read_back_${scenario} TIMEOUT 120
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_mcap.sh $<TARGET_FILE:ground> ${GROUND_NODE}
            ${GROUND_NPM_DIR}/node_modules ${scenario}
    LABELS mcap integration)
endforeach()
