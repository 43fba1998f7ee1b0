# ground::emu: the software-in-the-loop robot: plant and sensors from ground_core, the
# firmware of src/firmware through its HAL, link impairments, and the in-process run. No I/O:
# the real-time server on a link is src/emu_rt/.
ground_library(ground_emu ALIAS ground::emu
  SOURCES
    channel.cpp
    inprocess.cpp
    linked_robot.cpp
    robot.cpp
    scenario.cpp
  DEPS ground::core ground::firmware)
