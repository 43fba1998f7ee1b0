# ground::firmware: the robot-side program in C99 (float only, no heap, no recursion),
# reaching hardware only through include/firmware/hal.h.
add_library(ground_firmware STATIC
  firmware.c
  fw_estimator.c
  fw_h2.c
  fw_kanayama.c
  fw_link.c
  fw_math.c
  fw_model.c
  fw_setpoints.c
  fw_txq.c)
add_library(ground::firmware ALIAS ground_firmware)
target_include_directories(ground_firmware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ground_firmware PUBLIC ground::robotlink ground::libm)
ground_c_target(ground_firmware)
