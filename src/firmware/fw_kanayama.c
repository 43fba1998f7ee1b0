/* Kanayama + PI baseline (formulas in fw_kanayama.h). */
#include "firmware/fw_kanayama.h"

#include <math.h>

/* Below this reference speed the direction of pdot_r is noise: theta* holds. */
#define FW_KAN_MIN_SPEED 1.0e-4f

void fw_kan_init(fw_kan_state* st, float theta) {
  st->theta_star = fw_wrap_angle(theta);
  st->integ[0] = 0.0f;
  st->integ[1] = 0.0f;
}

void fw_kan_axle_reference(float lookahead, float theta_star, const fw_ref* ref,
                           fw_kan_axle_ref* out) {
  const float speed = sqrtf(ref->v[0] * ref->v[0] + ref->v[1] * ref->v[1]);
  out->x = ref->p[0] - lookahead * cosf(theta_star);
  out->y = ref->p[1] - lookahead * sinf(theta_star);
  out->theta = theta_star;
  if (speed > FW_KAN_MIN_SPEED) {
    const float delta = atan2f(ref->v[1], ref->v[0]) - theta_star;
    out->v = speed * cosf(delta);
    out->omega = speed * sinf(delta) / lookahead;
  } else {
    out->v = 0.0f;
    out->omega = 0.0f;
  }
}

void fw_kan_velocity(const fw_kan_gains* g, const fw_kin* x, const fw_kan_axle_ref* r, float* v,
                     float* omega, float e[3]) {
  const float c = cosf(x->theta);
  const float s = sinf(x->theta);
  const float dx = r->x - x->x;
  const float dy = r->y - x->y;
  e[0] = c * dx + s * dy;
  e[1] = -s * dx + c * dy;
  e[2] = fw_wrap_angle(r->theta - x->theta);
  *v = r->v * cosf(e[2]) + g->kx * e[0];
  *omega = r->omega + r->v * (g->ky * e[1] + g->ktheta * sinf(e[2]));
}

/* One wheel's PI loop with back-emf feed-forward: the volts before saturation. */
static float wheel_pi(const fw_model* m, const fw_kan_gains* g, float target, float measured,
                      float integ) {
  return m->volts_per_radps * target + g->kp * (target - measured) + g->ki * integ;
}

void fw_kan_step(const fw_model* m, const fw_kan_gains* g, const fw_kin* x,
                 const float wheel_rate[2], const fw_ref* ref, float dt, fw_kan_state* st,
                 fw_kan_out* out) {
  const float r = m->wheel_radius;
  const float rr = m->half_track;
  float v[2];
  fw_kan_axle_reference(m->lookahead, st->theta_star, ref, &out->axle);
  fw_kan_velocity(g, x, &out->axle, &out->v_cmd, &out->omega_cmd, out->e);
  out->target_right = (out->v_cmd + rr * out->omega_cmd) / r;
  out->target_left = (out->v_cmd - rr * out->omega_cmd) / r;
  out->u_left = wheel_pi(m, g, out->target_left, wheel_rate[0], st->integ[0]);
  out->u_right = wheel_pi(m, g, out->target_right, wheel_rate[1], st->integ[1]);
  /* Both wheels scaled together (the commanded v, omega keep their ratio); the integrators
   * hold while the command is scaled (conditional integration: anti-windup). */
  v[0] = out->u_left;
  v[1] = out->u_right;
  out->saturated = fw_saturate_pair(v, m->v_supply);
  out->volts_left = v[0];
  out->volts_right = v[1];
  if (!out->saturated) {
    st->integ[0] += (out->target_left - wheel_rate[0]) * dt;
    st->integ[1] += (out->target_right - wheel_rate[1]) * dt;
  }
  /* theta* advances with this tick's reference (explicit Euler). */
  st->theta_star = fw_wrap_angle(st->theta_star + out->axle.omega * dt);
}
