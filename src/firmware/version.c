/* Firmware identity, reported in HELLO_ACK. */
#include "firmware/firmware.h"

const char* fw_version_string(void) { return "1.0.0"; }
