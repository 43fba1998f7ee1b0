# ground::emu_rt: the emulated robot served in real time on a byte link (`ground emu`), above
# both the emulator and the transports.
ground_library(ground_emu_rt ALIAS ground::emu_rt
  SOURCES emu_server.cpp
  DEPS ground::emu ground::io)
