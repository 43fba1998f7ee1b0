# ground_io: Boost.Asio transports, the real-time session driver and the run-log writer.
file(GLOB IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ground_library(ground_io SOURCES ${IO_SOURCES}
  DEPS ground_core ground_emu Boost::headers Threads::Threads spdlog::spdlog fmt::fmt)
