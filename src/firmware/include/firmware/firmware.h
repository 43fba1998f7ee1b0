/* The robot firmware: top-level API.
 *
 * fw_init() once, then fw_service() as often as the main loop can (the emulator calls it
 * every 1 ms of virtual time). fw_service reads the UART through the HAL, handles frames,
 * runs the control tick every control_period_ms (SET_PARAMS; FW_DEFAULT_CONTROL_PERIOD_MS until
 * then) and sends telemetry at the configured
 * period, all scheduled by the HAL clock. All state lives in one fw_state struct, no heap.
 * The detailed layout of fw_state is given in fw_state.h.
 *
 * HAL use:
 *   fw_init: micros() once, read_encoders() once (odometry baseline), set_motor_volts(0, 0),
 *     uart_write() for EVENT RESET.
 *   each fw_service: micros() once (more only to stamp a PONG); uart_read() with a 32-byte
 *     buffer until it returns fewer than 32 (at most 16 calls: 512 bytes per service);
 *     on a control tick read_encoders(), read_ins() and set_motor_volts() once each, the
 *     motors at 0 V in every state but ARMED/RUNNING/STOPPING; set_motor_volts(0, 0) at
 *     once when an ESTOP is handled or a run ends (STOPPED); uart_write() at most twice when bytes
 * are queued (it may take fewer bytes than offered; the rest waits for the next service). Nothing
 *     blocks; no HAL call is made from anywhere else.
 * Timing: a control tick runs at the first fw_service at or after each control-period deadline;
 *   dt is measured from the HAL clock (clamped to 2 periods), and a schedule more than a period
 *   late is re-based (fw_stats.control_overruns) rather than caught up. Call fw_service at
 *   least every 1 ms for the 1 ms watchdog/PONG resolution the tests assume; anything up to
 *   a few ms works, with that much jitter on ticks and telemetry.
 * INS: read_ins() once per tick; yaw_rad is an absolute heading (any branch; only
 *   differences are used), yaw_rate_radps the gyro z rate, valid = 0 when there is no fresh
 *   reading (the heading then follows wheel odometry alone). The gyro bias is estimated. */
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

/* Counters (saturated time = saturated_ticks * the control period). */
const fw_stats* fw_get_stats(const fw_state* fw);

/* The link decoder's counters (CRC errors, COBS errors, ...). */
const rl_decoder_stats* fw_link_stats(const fw_state* fw);

#ifdef __cplusplus
}
#endif
#endif
