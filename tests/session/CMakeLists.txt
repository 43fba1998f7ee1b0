# The ground session (include/ground/session.hpp): hand-made frames, and the real firmware on the
# simulated plant in virtual time (each whole run takes milliseconds).
ground_add_test(NAME test_session
  SOURCES test_handshake.cpp test_streaming.cpp test_config_acks.cpp test_end_faults.cpp test_scenarios.cpp
    test_limits_deadlines.cpp
  LIBS ground::emu ground::core)

# The session's parts (include/ground/session/) on their own: the setpoint stream, the request
# tracker, resume planning, the timer table and the link meter.
ground_add_test(NAME test_session_parts
  SOURCES test_setpoint_stream.cpp test_requests.cpp test_resume.cpp test_timers.cpp test_link_meter.cpp
    test_budget.cpp test_hostile_robot.cpp
  LIBS ground::core)
