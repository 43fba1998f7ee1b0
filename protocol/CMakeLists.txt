# robotlink: the wire codec, C99 and freestanding (no heap, no stdio). Used by the firmware
# and, through ground_core's typed wrapper, by the ground side.
file(GLOB ROBOTLINK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
add_library(robotlink STATIC ${ROBOTLINK_SOURCES})
target_include_directories(robotlink PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
ground_c_target(robotlink)
