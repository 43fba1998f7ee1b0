/* The robot firmware: top-level API.
 *
 * fw_init() once, then fw_service() as often as the main loop can (the emulator calls it
 * every 1 ms of virtual time). fw_service reads the UART through the HAL, handles frames,
 * runs the control tick every FW_CONTROL_PERIOD_US and sends telemetry at the configured
 * period, all scheduled by the HAL clock. All state lives in one fw_state struct, no heap.
 * The detailed layout of fw_state is given in fw_state.h (written by the firmware). */
#ifndef GROUND_FIRMWARE_FIRMWARE_H
#define GROUND_FIRMWARE_FIRMWARE_H

#include <stdint.h>

#include "firmware/hal.h"

#ifdef __cplusplus
extern "C" {
#endif

#define FW_VERSION_MAJOR 1
#define FW_VERSION_MINOR 0
#define FW_VERSION_PATCH 0

#define FW_CONTROL_PERIOD_US 10000u /* 100 Hz control */
#define FW_SETPOINT_CAPACITY 32u    /* samples in the ring buffer, reported in HELLO_ACK */
#define FW_STATIC_RAM_BUDGET 1536u  /* bytes: sizeof(fw_state) must not exceed this */

#ifdef __cplusplus
}
#endif
#endif
