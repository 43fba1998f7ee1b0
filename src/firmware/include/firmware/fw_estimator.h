/* State estimation: wheel odometry fused with the INS for heading, filtered velocities.
 *
 * Frame: the pose of the axle midpoint A is (0, 0, 0) at fw_est_init and after
 * fw_est_reset_pose (the firmware calls it on every accepted HELLO: PROTOCOL.md 7.7); x, y in
 * metres, theta in (-pi, pi].
 *
 * Each update with encoder count differences (dn_L, dn_R) over dt:
 *   dphi_i = dn_i * 2 pi / cpr,  ds_i = r dphi_i,  ds = (ds_R + ds_L)/2,
 *   dtheta_odo = (ds_R - ds_L) / (2R).
 * Heading: the INS yaw is the absolute, low-frequency heading, the gyro rate the
 * high-frequency part, with the gyro bias estimated (second-order complementary filter):
 *   d = wrap(y - (theta + (g - b) dt))        (y: INS yaw, g: gyro rate, b: bias estimate)
 *   e = clamp(median(wrap(d_k - o), wrap(d_k-1 - o), wrap(d_k-2 - o)), +-FW_YAW_GATE_RAD)
 *   theta += (g - b) dt + k1 e dt,   b -= k2 e dt
 * with o the yaw offset (INS frame vs the run's frame), k1 = 2 wc, k2 = wc^2 (critically
 * damped), wc = FW_YAW_CROSSOVER: the gyro rules above wc, the INS yaw below it, and a slow
 * drift of the INS yaw is followed (it is the only absolute there is) while the bias state
 * takes up the gyro's. The median of three kills a single wild yaw reading; the clamp bounds
 * what a run of them can do. The wheels give the translation only.
 * Offset: o is never set from one reading. At rest (no encoder count for FW_REST_MS, or none
 * since fw_est_init, and the motors not driven) the heading holds, the gyro's reading is its
 * bias (b: the running mean of the rest samples for the first FW_REST_BIAS_TAU_S worth of them,
 * then a low-pass with that time constant) and o is the average of the median-of-three of
 * wrap(y - theta): o += w med, w = max(1/n, dt/FW_YAW_ALIGN_TAU_S), n the samples so far. The
 * INS yaw steers the heading once FW_YAW_ALIGN_MIN samples are in; before that (a robot that
 * never stood still) the heading is the gyro fused with the wheels' heading theta_odo at
 * FW_HEADING_CROSSOVER, as it was before issue 12. fw_est_reset_pose moves o with the frame
 * (o += theta), so the rest before a HELLO still counts. While the motors are driven (`driven`,
 * a run is active: ARMED holds its start point with the motors on) "no encoder count" is not
 * rest: the robot can creep and turn below one count (1440 counts/rev: 0.15 mm at the wheel),
 * and that turn would be learned as bias and offset (issue 11).
 * INS lost: no valid reading (valid = 0 or a NaN) for FW_INS_TIMEOUT_MS raises EVENT INS_LOST
 * (`event`, sent by the caller); ticks without a reading integrate the wheels' heading alone.
 * When readings come back the gyro is fused with the wheels while the yaw innovation against the
 * old offset is averaged for FW_INS_REJOIN_MS of consecutive readings; then EVENT INS_RESTORED
 * and the INS yaw rules again: with the old offset (arg 0: the filter takes back the wheels'
 * drift of the outage) when the mean is within FW_INS_REFRAME_RAD, else (arg 1: the INS came
 * back in another frame, e.g. after its own reset) with o moved by that mean. Detail: |mean|
 * [mrad].
 * Position: x += ds cos(theta_mid), y += ds sin(theta_mid), theta_mid = heading mid-step.
 * Velocities (issue 12: they were ds/dt and the heading's rate through a 15 Hz first-order
 * low-pass, whose lag, about 16 ms, sat next to the law's inner time constants): one observer
 * per channel, forward (measured increment ds) and yaw (measured increment: the heading's own
 * dtheta above, gyro + INS yaw, or the wheels' alone without a reading). Each has the states
 * d = estimated - measured position (a residual, so that no growing position is kept in float),
 * the rate z (v or omega) and a disturbance acceleration b (friction, model error), and is
 * driven by the model's acceleration a from the volts applied over the step (fw_model, DESIGN.md
 * section 3; a = 0 without a model or volts: then a plain rate tracker):
 *   w_L,R = (v -+ R omega)/r,  tau_i = (u_i - volts_per_radps w_i) / volts_per_nm,
 *   a_v = ((tau_R + tau_L)/r + m d omega^2) / Mbar_v,
 *   a_w = (R (tau_R - tau_L)/r - m d v omega) / Mbar_w      (at the start of the step's v, omega)
 *   predict  dm = d + z dt + (a + b) dt^2/2 - dq,  z += (a + b) dt
 *   correct  z -= l2 dm,  b -= l3 dm,  d = dm - l1 dm
 * with the steady-state gains that put the three error poles at p = exp(-min(wo dt,
 * FW_VEL_OBS_MAX_WT)), wo = FW_VEL_OBS_RADPS, for any period: l1 = 1 - p^3, l2 = 3 (1-p)^2 (1+p)
 * / (2 dt), l3 = (1-p)^3 / dt^2. A constant model error or friction is taken up by b: no bias at
 * constant speed; while the speed changes the error is what b has not followed yet (bounded by the
 * model error over wo). The wheel rates the baseline's wheel PIs use come from (v, omega):
 * fw_est_wheel_rates. */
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
  fw_kin kin;          /* pose of A and the observers' v [m/s], omega [rad/s] */
  float obs_d[2];      /* observers: estimated - measured position, forward [m], yaw [rad] */
  float obs_b[2];      /* observers: disturbance acceleration [m/s^2], [rad/s^2] */
  float gyro_bias;     /* [rad/s] */
  float theta_odo;     /* odometric heading (wheels only) [rad], wrapped */
  int32_t enc[2];      /* last encoder counts, left, right */
  fw_ins_reading ins;  /* last INS reading (for telemetry) */
  uint8_t rest_ms;     /* [ms] of consecutive ticks without an encoder count (saturates) */
  uint8_t bias_n;      /* gyro samples averaged into gyro_bias at rest so far (saturates) */
  uint8_t driven;      /* set by the caller: the motors are commanded (a run is active) */
  float yaw_offset;    /* o: INS yaw - heading [rad] (INS frame vs the run's frame) */
  float yaw_d[2];      /* the last two d = wrap(y - predicted heading) [rad] (median of three) */
  float rejoin_sum;    /* sum of the yaw innovations since the INS answered again [rad] */
  uint16_t yaw_n;      /* rest samples averaged into yaw_offset (saturates) */
  uint8_t yaw_hist;    /* how many of yaw_d hold a reading (0..2) */
  uint8_t ins_miss_ms; /* [ms] since the last valid INS reading (saturates) */
  uint8_t ins_lost;    /* 1 from EVENT INS_LOST until EVENT INS_RESTORED */
  uint8_t rejoin_n;    /* readings in rejoin_sum */
  uint8_t rejoin_ms;   /* [ms] of consecutive valid readings while lost (saturates) */
  uint8_t event;       /* EVENT for the caller to send (RL_EV_INS_*), 0: none; it clears it */
  uint8_t event_arg;
  uint16_t event_detail;
} fw_estimator;

void fw_est_init(fw_estimator* est, int32_t enc_left, int32_t enc_right);

/* Make the current pose the origin (0, 0, 0); velocities, gyro bias and encoder baseline
 * carry on, and the yaw offset moves with the frame (the INS alignment carries on too). */
void fw_est_reset_pose(fw_estimator* est);

/* One step of dt seconds (dt > 0). model may be null (no SET_PARAMS yet): then only the
 * encoder counts and the heading from the INS are tracked. */
void fw_est_update(fw_estimator* est, const fw_model* model, int32_t enc_left, int32_t enc_right,
                   const fw_ins_reading* ins, float dt);

/* The same with the volts applied to the motors over the step (left, right [V]; NULL: unknown,
 * the observers then have no model input). */
void fw_est_update_u(fw_estimator* est, const fw_model* model, int32_t enc_left, int32_t enc_right,
                     const fw_ins_reading* ins, const float volts[2], float dt);

/* The wheel rates (left, right [rad/s]) of the estimated (v, omega); 0, 0 without a model. */
void fw_est_wheel_rates(const fw_estimator* est, const fw_model* model, float out[2]);

#ifdef __cplusplus
}
#endif
#endif
