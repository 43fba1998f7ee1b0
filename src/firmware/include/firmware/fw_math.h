/* Small float helpers and the plain types shared by the firmware modules.
 *
 * float only (no double), no heap; every function is pure. */
#ifndef GROUND_FIRMWARE_FW_MATH_H
#define GROUND_FIRMWARE_FW_MATH_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define FW_PI 3.14159265358979f
#define FW_TWO_PI 6.28318530717959f

/* Fixed-point scales of the wire (value = raw * LSB). The same figures as RL_*_LSB_* in
 * robotlink/messages.h, restated as float constants so that no double enters the firmware
 * (a test checks that they agree). */
#define FW_POS_LSB_M 1.0e-4f
#define FW_VEL_LSB_MPS 1.0e-4f
#define FW_ACC_LSB_MPS2 1.0e-3f
#define FW_ANGLE_LSB_RAD 1.0e-4f
#define FW_RATE_LSB_RADPS 1.0e-3f
#define FW_WHEEL_LSB_RADPS 1.0e-2f
#define FW_VOLT_LSB_V 1.0e-3f
#define FW_ERR_LSB_M 1.0e-4f

/* Row-major 2x2 matrix [[a11, a12], [a21, a22]]. */
typedef struct fw_mat2 {
  float a11, a12, a21, a22;
} fw_mat2;

/* Reference of the controlled point C at one instant. */
typedef struct fw_ref {
  float p[2]; /* p_r [m] */
  float v[2]; /* dp_r/dt [m/s] */
  float a[2]; /* d2p_r/dt2 [m/s^2] */
} fw_ref;

/* Estimated configuration and velocities of the axle midpoint A. */
typedef struct fw_kin {
  float x, y;  /* [m] */
  float theta; /* [rad] */
  float v;     /* forward speed of A [m/s] */
  float omega; /* yaw rate [rad/s] */
} fw_kin;

/* Angle wrapped to (-pi, pi]; inputs within a few turns (bounded: no loop). */
float fw_wrap_angle(float a);
float fw_clampf(float x, float lo, float hi);
float fw_absf(float x);

/* |u| <= limit; *clipped is set to 1 when u was clipped (left untouched otherwise). */
float fw_saturate(float u, float limit, uint8_t* clipped);

/* Both wheels' volts within [-limit, limit] together, keeping the command's direction: when
 * either exceeds the limit, both are scaled by the one factor limit / max(|u_L|, |u_R|), so
 * their ratio (the ratio of the common and differential parts: the direction of the force the
 * law asked for) is kept. A NaN in either gives 0 V on both. Returns 1 when it scaled (or
 * zeroed), 0 when the command was within the limit and is unchanged. */
uint8_t fw_saturate_pair(float u[2], float limit);

/* Round half away from zero and saturate to the integer range (NaN -> 0). */
int16_t fw_to_i16(float x);
int32_t fw_to_i32(float x);

/* a - b of two cumulative counters, wrap-safe and free of implementation-defined
 * conversions (the difference modulo 2^32, read as two's complement). */
int32_t fw_diff_i32(int32_t a, int32_t b);

/* 1 when the uint32 microsecond clock now has reached deadline, assuming the two are
 * less than 2^31 us (35 min) apart: the wrap-safe (now - deadline) >= 0. */
int fw_time_reached(uint32_t now, uint32_t deadline);

/* 2x2 algebra through pointers (no struct copies on a small stack). out may alias an
 * input in every function. */
void fw_mat2_mul(const fw_mat2* a, const fw_mat2* b, fw_mat2* out);  /* a b */
void fw_mat2_tmul(const fw_mat2* a, const fw_mat2* b, fw_mat2* out); /* a^T b */
void fw_mat2_transpose(const fw_mat2* a, fw_mat2* out);
void fw_mat2_add(const fw_mat2* a, const fw_mat2* b, fw_mat2* out);
void fw_mat2_scale(const fw_mat2* a, float k, fw_mat2* out);
void fw_mat2_vec(const fw_mat2* a, const float x[2], float out[2]);  /* a x */
void fw_mat2_tvec(const fw_mat2* a, const float x[2], float out[2]); /* a^T x */

#ifdef __cplusplus
}
#endif
#endif
