/* Baseline controller: Kanayama et al. 1990 kinematic law + PI wheel-speed loops, written
 * once, fed the same reference of the controlled point C as the H2 law.
 *
 * Ideal heading (one float state, set to the robot heading at START):
 *   V_r = |pdot_r|, psi_r = atan2(pdot_r),  d(theta*)/dt = (V_r / L) sin(psi_r - theta*).
 * Axle reference (the feasible motion of A that puts C on p_r):
 *   q_r = p_r - L (cos theta*, sin theta*),  theta_r = theta*,
 *   v_r = V_r cos(psi_r - theta*),  omega_r = d(theta*)/dt.
 * Kanayama: robot-frame errors
 *   e_x = cos th (x_r - x) + sin th (y_r - y),  e_y = -sin th (x_r - x) + cos th (y_r - y),
 *   e_th = wrap(theta_r - th);
 *   v = v_r cos e_th + k_x e_x,  omega = omega_r + v_r (k_y e_y + k_th sin e_th).
 * Wheel targets omega_R* = (v + R omega)/r, omega_L* = (v - R omega)/r; per wheel
 *   u = N K_b omega* + k_p (omega* - omega_meas) + k_i I,
 * both wheels' u scaled together to |u| <= V_supply (fw_saturate_pair: the direction of the
 * command is kept), and I += (omega* - omega_meas) dt only on ticks that were not scaled
 * (anti-windup). */
#ifndef GROUND_FIRMWARE_FW_KANAYAMA_H
#define GROUND_FIRMWARE_FW_KANAYAMA_H

#include <stdint.h>

#include "firmware/fw_math.h"
#include "firmware/fw_model.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct fw_kan_gains {
  float kx;     /* [1/s] */
  float ky;     /* [1/m^2] */
  float ktheta; /* [1/m] */
  float kp;     /* [V s/rad] */
  float ki;     /* [V/rad] */
} fw_kan_gains;

typedef struct fw_kan_state {
  float theta_star; /* ideal heading theta* [rad] */
  float integ[2];   /* PI integrators, left, right [rad] */
} fw_kan_state;

typedef struct fw_kan_axle_ref {
  float x, y, theta; /* q_r [m], theta_r [rad] */
  float v, omega;    /* v_r [m/s], omega_r = d(theta*)/dt [rad/s] */
} fw_kan_axle_ref;

typedef struct fw_kan_out {
  fw_kan_axle_ref axle;            /* axle reference of this tick */
  float e[3];                      /* e_x, e_y [m], e_th [rad] */
  float v_cmd, omega_cmd;          /* Kanayama output [m/s], [rad/s] */
  float target_left, target_right; /* wheel-rate targets [rad/s] */
  float u_left, u_right;           /* PI output before saturation [V] */
  float volts_left, volts_right;   /* commanded [V] */
  uint8_t saturated;
} fw_kan_out;

void fw_kan_init(fw_kan_state* st, float theta);

/* Axle reference for the current theta* (no state change). */
void fw_kan_axle_reference(float lookahead, float theta_star, const fw_ref* ref,
                           fw_kan_axle_ref* out);

/* Kanayama's law: v, omega and the robot-frame errors e[3]. */
void fw_kan_velocity(const fw_kan_gains* g, const fw_kin* x, const fw_kan_axle_ref* r, float* v,
                     float* omega, float e[3]);

/* One control step of dt seconds: reference, law, PI loops; advances theta* and the
 * integrators in st. wheel_rate[2] = measured left, right [rad/s]. */
void fw_kan_step(const fw_model* m, const fw_kan_gains* g, const fw_kin* x,
                 const float wheel_rate[2], const fw_ref* ref, float dt, fw_kan_state* st,
                 fw_kan_out* out);

#ifdef __cplusplus
}
#endif
#endif
