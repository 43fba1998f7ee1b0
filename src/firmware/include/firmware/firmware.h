/* The robot firmware: top-level API.
 *
 * fw_init() once, then fw_service() as often as the main loop can (the emulator calls it
 * every 1 ms of virtual time). fw_service reads the UART through the HAL, handles frames,
 * runs the control tick every FW_CONTROL_PERIOD_US and sends telemetry at the configured
 * period, all scheduled by the HAL clock. All state lives in one fw_state struct, no heap.
 * The detailed layout of fw_state is given in fw_state.h.
 *
 * HAL use per fw_service call: micros() once or twice; uart_read() until it returns fewer
 * bytes than asked (at most FW_RX_MAX_CHUNKS calls); on a control tick read_encoders(),
 * read_ins() and set_motor_volts() once each; set_motor_volts(0, 0) at once on ESTOP;
 * uart_write() at most twice when bytes are queued. Nothing blocks. */
#ifndef GROUND_FIRMWARE_FIRMWARE_H
#define GROUND_FIRMWARE_FIRMWARE_H

#include <stdint.h>

#include "firmware/fw_config.h"
#include "firmware/fw_state.h"
#include "firmware/hal.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Reset everything, read the encoders once (odometry origin: pose (0, 0, 0) here and again
 * at every accepted HELLO), queue and send EVENT RESET. hal must outlive fw. */
void fw_init(fw_state* fw, const fw_hal* hal, uint32_t robot_id);

/* Call every 1 ms (or faster); schedules by hal->micros. */
void fw_service(fw_state* fw);

/* rl_robot_state. */
uint8_t fw_robot_state(const fw_state* fw);

/* Reference of the controlled point at the current control tick and its trajectory time;
 * returns 1 when a reference is active (ARMED/RUNNING/STOPPING), else 0 (outputs untouched). */
int fw_current_reference(const fw_state* fw, float p_ref[2], float* traj_time_s);

/* Estimated pose of the axle midpoint A: x, y [m], theta [rad]; v [m/s], omega [rad/s]. */
void fw_estimate(const fw_state* fw, fw_kin* out);

/* Last motor command [V]. */
void fw_motor_volts(const fw_state* fw, float* left, float* right);

/* Counters (saturated time = saturated_ticks * FW_CONTROL_PERIOD_US). */
const fw_stats* fw_get_stats(const fw_state* fw);

/* The link decoder's counters (CRC errors, COBS errors, ...). */
const rl_decoder_stats* fw_link_stats(const fw_state* fw);

#ifdef __cplusplus
}
#endif
#endif
