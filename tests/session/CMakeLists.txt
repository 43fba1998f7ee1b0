# The ground session (include/ground/session.hpp): hand-made frames, and the real firmware on the
# simulated plant in virtual time (each whole run takes milliseconds).
ground_add_test(NAME test_session
  SOURCES test_handshake.cpp test_streaming.cpp
  LIBS ground_emu ground_core)
