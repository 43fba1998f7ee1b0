# ground_firmware: the robot-side program in C99 (float only, no heap, no recursion),
# reaching hardware only through include/firmware/hal.h.
file(GLOB FIRMWARE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(ground_firmware STATIC ${FIRMWARE_SOURCES})
target_include_directories(ground_firmware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ground_firmware PUBLIC robotlink)
find_library(MATH_LIBRARY m)
if(MATH_LIBRARY)
  target_link_libraries(ground_firmware PUBLIC ${MATH_LIBRARY})
endif()
ground_c_target(ground_firmware)
