# ground::io: Boost.Asio transports, the executor (virtual and wall-clock time), the real-time
# session driver and the run-log writer. Moves bytes; knows nothing of the emulator.
ground_library(ground_io ALIAS ground::io
  SOURCES
    driver.cpp
    executor.cpp
    link.cpp
    view_server.cpp
    paced.cpp
    ports.cpp
    pty.cpp
    rfcomm.cpp
    runlog_writer.cpp
    serial.cpp
    tcp.cpp
  DEPS ground::core Boost::headers Threads::Threads fmt::fmt)
