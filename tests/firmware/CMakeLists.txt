# Firmware tests: the C API through a fake HAL (controllable clock), plus the pure modules.
ground_add_test(NAME test_firmware
  SOURCES fw_harness.cpp test_fw_math.cpp test_fw_setpoints.cpp test_fw_h2.cpp
          test_fw_kanayama.cpp test_fw_estimator.cpp test_fw_link.cpp
          test_fw_closed_loop.cpp
  LIBS ground::firmware ground::robotlink
  LABELS firmware)
ground_cxx_target(test_firmware)

# The firmware against the ground side's C++ codec wrapper (ground::wire in ground_core).
ground_add_test(NAME test_firmware_wire
  SOURCES fw_harness.cpp test_fw_wire.cpp
  LIBS ground::firmware ground::core
  LABELS firmware)
ground_cxx_target(test_firmware_wire)
