/* Hardware abstraction of the robot firmware: the only way the firmware reaches hardware.
 *
 * On the dsPIC30F4011 these are thin wrappers over a timer, the QEI/encoder inputs, the INS
 * UART, the PWM H-bridges and the Bluetooth UART. On the host the emulator (src/emu) and
 * the firmware tests provide them. All calls are non-blocking. */
#ifndef GROUND_FIRMWARE_HAL_H
#define GROUND_FIRMWARE_HAL_H

#include <stddef.h>
#include <stdint.h>

#include "firmware/fw_math.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct fw_ins_reading {
  float yaw_rad;        /* absolute heading, radians, any branch */
  float yaw_rate_radps; /* gyro z */
  float ax_mps2;        /* body-frame forward acceleration */
  float ay_mps2;        /* body-frame lateral acceleration */
  uint8_t valid;        /* 0 when the INS has no fresh reading */
} fw_ins_reading;

typedef struct fw_hal {
  void* ctx;
  /* Free-running microsecond clock; wraps at 2^32 (the firmware uses differences only). */
  uint32_t (*micros)(void* ctx);
  /* Cumulative quadrature counts of the left and right wheel (forward = increasing). */
  void (*read_encoders)(void* ctx, int32_t* left, int32_t* right);
  void (*read_ins)(void* ctx, fw_ins_reading* out);
  /* Motor voltage commands, already within [-V_supply, V_supply]. */
  void (*set_motor_volts)(void* ctx, float left, float right);
  /* Up to max received bytes into buf; returns how many (0 when none). */
  size_t (*uart_read)(void* ctx, uint8_t* buf, size_t max);
  /* Queue up to len bytes for transmission; returns how many were accepted. */
  size_t (*uart_write)(void* ctx, const uint8_t* buf, size_t len);
  /* Optional, NULL on a robot: a diagnostic hook of the emulator. When set, the control tick
   * calls it after the estimator's update and before the control law, with the estimate the
   * law is about to read (pose of A, v, omega); the emulator's scenario "controller_state":
   * "truth" overwrites it there with the plant's true state. Nothing else in the firmware
   * reads it. */
  void (*estimate_hook)(void* ctx, fw_kin* estimate);
} fw_hal;

#ifdef __cplusplus
}
#endif
#endif
