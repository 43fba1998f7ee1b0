# The ground session (include/ground/session.hpp): hand-made frames, and the real firmware on the
# simulated plant in virtual time (each whole run takes milliseconds).
ground_add_test(NAME test_session
  SOURCES test_handshake.cpp test_streaming.cpp test_config_acks.cpp test_end_faults.cpp test_scenarios.cpp
  LIBS ground::emu ground::core)
