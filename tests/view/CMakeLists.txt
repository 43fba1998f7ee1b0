# The live view (`--view`, README "Live view"): the real `ground` binary in another process,
# talked to over HTTP and WebSocket by Python (standard library only, a hand-written RFC 6455
# client), and opened in headless Chromium driven over its DevTools protocol. Label: view.
# The pure parts (coalescing, token, messages) are tests/core/test_live_feed.cpp.
find_package(Python3 COMPONENTS Interpreter)
if(NOT Python3_Interpreter_FOUND)
  message(WARNING "python3 not found: the live view tests are not registered")
  return()
endif()

ground_add_test(NAME view_http
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/view_http_test.py
          --ground $<TARGET_FILE:ground>
  LABELS view TIMEOUT 90)

ground_add_test(NAME view_replay
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/view_replay_test.py
          --ground $<TARGET_FILE:ground>
  LABELS view TIMEOUT 90)

ground_add_test(NAME view_emu
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/view_emu_test.py
          --ground $<TARGET_FILE:ground>
  LABELS view TIMEOUT 90)

# THE browser test (issue 15): skipped (exit 77) only when no chromium is installed.
ground_add_test(NAME view_browser
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.py
          --ground $<TARGET_FILE:ground> --screenshot ${PROJECT_BINARY_DIR}/live-view.png
  LABELS view TIMEOUT 120)
set_tests_properties(view_browser PROPERTIES SKIP_RETURN_CODE 77)
