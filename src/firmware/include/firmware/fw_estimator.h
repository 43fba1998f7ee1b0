/* State estimation: wheel odometry fused with the INS for heading, filtered velocities.
 *
 * Frame: the pose of the axle midpoint A is (0, 0, 0) at fw_est_init and after
 * fw_est_reset_pose (the firmware calls it on every accepted HELLO: PROTOCOL.md 7.7); x, y in
 * metres, theta in (-pi, pi].
 *
 * Each update with encoder count differences (dn_L, dn_R) over dt:
 *   dphi_i = dn_i * 2 pi / cpr,  ds_i = r dphi_i,  ds = (ds_R + ds_L)/2,
 *   dtheta_odo = (ds_R - ds_L) / (2R).
 * Heading, when the INS reading is valid: second-order complementary filter
 *   e = wrap(yaw_ins + offset - (theta + (g - b) dt))      (innovation of the prediction)
 *   theta += (g - b) dt + k1 e dt,   b -= k2 e dt   (g: gyro rate, b: bias estimate)
 * with k1 = 2 wc, k2 = wc^2 (critically damped), wc = FW_HEADING_CROSSOVER (0.5 rad/s):
 * the gyro rules above wc, the INS yaw below it, and the gyro bias is learned with the same
 * time constant (2 s). offset aligns the INS yaw with the odometry frame at the first valid
 * reading. Without a valid INS reading the heading integrates dtheta_odo.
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
  fw_kin kin;              /* pose of A and filtered v [m/s], omega [rad/s] */
  float wheel_rate[2];     /* filtered wheel rates, left, right [rad/s] */
  float gyro_bias;         /* [rad/s] */
  float yaw_offset;        /* odometry-frame heading minus INS yaw [rad] */
  int32_t enc[2];          /* last encoder counts, left, right */
  fw_ins_reading ins;      /* last INS reading (for telemetry) */
  uint8_t yaw_offset_set;  /* offset captured */
} fw_estimator;

void fw_est_init(fw_estimator* est, int32_t enc_left, int32_t enc_right);

/* Make the current pose the origin (0, 0, 0); velocities, gyro bias and encoder baseline
 * carry on, the INS yaw offset is captured again at the next valid reading. */
void fw_est_reset_pose(fw_estimator* est);

/* One step of dt seconds (dt > 0). model may be null (no SET_PARAMS yet): then only the
 * encoder counts and the heading from the INS are tracked. */
void fw_est_update(fw_estimator* est, const fw_model* model, int32_t enc_left,
                   int32_t enc_right, const fw_ins_reading* ins, float dt);

#ifdef __cplusplus
}
#endif
#endif
