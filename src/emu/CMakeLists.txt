# ground_emu: the software-in-the-loop robot: plant and sensors from ground_core, the
# firmware of src/firmware through its HAL, and link impairments.
file(GLOB EMU_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ground_library(ground_emu SOURCES ${EMU_SOURCES} DEPS ground_core ground_firmware)
