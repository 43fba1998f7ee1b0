/* State estimation: wheel odometry fused with the INS for heading, filtered velocities.
 *
 * Frame: the pose of the axle midpoint A is (0, 0, 0) at fw_est_init and after
 * fw_est_reset_pose (the firmware calls it on every accepted HELLO: PROTOCOL.md 7.7); x, y in
 * metres, theta in (-pi, pi].
 *
 * Each update with encoder count differences (dn_L, dn_R) over dt:
 *   dphi_i = dn_i * 2 pi / cpr,  ds_i = r dphi_i,  ds = (ds_R + ds_L)/2,
 *   dtheta_odo = (ds_R - ds_L) / (2R).
 * Heading: the INS yaw RATE fused with the odometric heading (second-order complementary
 * filter with a gyro bias estimate):
 *   theta_odo += dtheta_odo
 *   e = wrap(theta_odo - (theta + (g - b) dt))             (innovation of the prediction)
 *   theta += (g - b) dt + k1 e dt,   b -= k2 e dt   (g: gyro rate, b: bias estimate)
 * with k1 = 2 wc, k2 = wc^2 (critically damped), wc = FW_HEADING_CROSSOVER: the gyro rules
 * above wc (wheel slip, encoder quantisation), the wheels below it (no drift).
 * At rest (no encoder count for FW_REST_MS, or none since fw_est_init, and the motors not
 * driven) the gyro's reading is its bias: b is the running mean of the rest samples for the
 * first FW_REST_BIAS_TAU_S worth of them, then a low-pass with that time constant, and the
 * heading holds, so a robot that stood still for a few ticks starts with its bias known. While
 * the motors are driven (`driven`, a run is active: ARMED holds its start point with the motors
 * on) "no encoder count" is not rest: the robot can creep and turn below one count (1440
 * counts/rev: 0.15 mm at the wheel), and that turn would be learned as bias and hidden from the
 * heading (issue 11: it made the true error depend on how long START took to arrive).
 * The INS absolute yaw is not used for the heading, only reported: a magnetometer yaw is
 * noisy and disturbed indoors, and aligning it with the odometry frame from any one reading
 * turns that reading's noise into a lasting heading error (0.01 rad of yaw noise gave 9.7 mm
 * of true RMS error on the reference circle). Without a valid INS reading the heading
 * integrates dtheta_odo alone.
 * Position: x += ds cos(theta_mid), y += ds sin(theta_mid), theta_mid = heading mid-step.
 * Velocities: v = ds/dt, omega = g - b (INS) or dtheta_odo/dt, wheel rates dphi_i/dt, each
 * through a first-order low-pass with cut-off FW_VEL_LPF_HZ (15 Hz): y += a (x - y),
 * a = dt / (dt + 1/(2 pi fc)), about 0.49 at the 10 ms control tick. */
#ifndef GROUND_FIRMWARE_FW_ESTIMATOR_H
#define GROUND_FIRMWARE_FW_ESTIMATOR_H

#include <stdint.h>

#include "firmware/fw_config.h"
#include "firmware/fw_math.h"
#include "firmware/fw_model.h"
#include "firmware/hal.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct fw_estimator {
  fw_kin kin;          /* pose of A and filtered v [m/s], omega [rad/s] */
  float wheel_rate[2]; /* filtered wheel rates, left, right [rad/s] */
  float gyro_bias;     /* [rad/s] */
  float theta_odo;     /* odometric heading (wheels only) [rad], wrapped */
  int32_t enc[2];      /* last encoder counts, left, right */
  fw_ins_reading ins;  /* last INS reading (for telemetry) */
  uint8_t rest_ms;     /* [ms] of consecutive ticks without an encoder count (saturates) */
  uint8_t bias_n;      /* gyro samples averaged into gyro_bias at rest so far (saturates) */
  uint8_t driven;      /* set by the caller: the motors are commanded (a run is active) */
} fw_estimator;

void fw_est_init(fw_estimator* est, int32_t enc_left, int32_t enc_right);

/* Make the current pose the origin (0, 0, 0); velocities, gyro bias and encoder baseline
 * carry on. */
void fw_est_reset_pose(fw_estimator* est);

/* One step of dt seconds (dt > 0). model may be null (no SET_PARAMS yet): then only the
 * encoder counts and the heading from the INS are tracked. */
void fw_est_update(fw_estimator* est, const fw_model* model, int32_t enc_left, int32_t enc_right,
                   const fw_ins_reading* ins, float dt);

#ifdef __cplusplus
}
#endif
#endif
