/* The robot model the controllers and the estimator use, derived once from SET_PARAMS.
 *
 * Only the combinations the firmware needs are kept (DESIGN.md section 3):
 *   Mbar = diag(m + 2 N^2 J_m / r^2,  I_c + m d^2 + 2 N^2 J_m R^2 / r^2)
 *   Vbar(omega) = [[0, -m d omega], [m d omega, 0]]
 *   DC-motor inversion u_V = (R_a / (N K_T)) tau + N K_b omega_wheel, |u_V| <= V_supply. */
#ifndef GROUND_FIRMWARE_FW_MODEL_H
#define GROUND_FIRMWARE_FW_MODEL_H

#include <stdint.h>

#include "robotlink/messages.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct fw_model {
  float mass;            /* m [kg] */
  float mass_d;          /* m d [kg m] (Vbar) */
  float mbar_v;          /* Mbar(1,1) [kg] */
  float mbar_w;          /* Mbar(2,2) [kg m^2] */
  float lookahead;       /* L [m] */
  float wheel_radius;    /* r [m] */
  float half_track;      /* R [m] */
  float volts_per_nm;    /* R_a / (N K_T) [V/(N m)], wheel torque -> volts */
  float volts_per_radps; /* N K_b [V s/rad], wheel rate -> back-emf volts */
  float v_supply;        /* [V] */
  float rad_per_count;   /* 2 pi / encoder_cpr [rad] */
} fw_model;

/* The model of a parameter set that rl_check_params accepted (within its bounds every
 * derived figure is finite and positive, so no further check is needed). The link fields
 * (telemetry_period_ms, watchdog_ms) are not part of the model. */
void fw_model_from_params(const rl_set_params* p, fw_model* out);

#ifdef __cplusplus
}
#endif
#endif
