# Transport tests: real pseudo-terminals through the kernel tty layer, real TCP sockets on
# loopback, a fake sysfs tree for port discovery.
ground_add_test(NAME test_io
  SOURCES test_link_spec.cpp test_serial_pty.cpp test_tcp_rfcomm.cpp test_paced.cpp
          test_ports.cpp test_executor.cpp
  LIBS ground::io
  LABELS io)

# `ground ports` as a process.
ground_add_test(NAME test_io_cli SOURCES test_cmd_ports.cpp
  LIBS nlohmann_json::nlohmann_json
  LABELS io cli)
add_dependencies(test_io_cli ground)
