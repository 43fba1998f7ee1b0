/* Derived model figures, computed once per SET_PARAMS instead of every control tick. */
#include "firmware/fw_model.h"

#include "firmware/fw_math.h"

void fw_model_from_params(const rl_set_params* p, fw_model* out) {
  const float r = p->wheel_radius_m;
  const float rr = p->half_track_m;
  const float n = p->gear_ratio;
  /* Rotor inertia reflected to each wheel is N^2 J_m; two wheels rolling without slip
   * add 2 N^2 J_m / r^2 to the mass and 2 N^2 J_m R^2 / r^2 to the yaw inertia. */
  const float rotor = 2.0f * n * n * p->rotor_inertia_kgm2 / (r * r);
  out->mass = p->mass_kg;
  out->mass_d = p->mass_kg * p->com_offset_m;
  out->mbar_v = p->mass_kg + rotor;
  out->mbar_w = p->inertia_kgm2 + p->mass_kg * p->com_offset_m * p->com_offset_m + rotor * rr * rr;
  out->lookahead = p->lookahead_m;
  out->wheel_radius = r;
  out->half_track = rr;
  out->volts_per_nm = p->motor_resistance_ohm / (n * p->torque_constant_nm_a);
  out->volts_per_radps = n * p->backemf_constant_vs_rad;
  out->v_supply = p->supply_voltage_v;
  out->rad_per_count = FW_TWO_PI / (float)p->encoder_cpr;
}
