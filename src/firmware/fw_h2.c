/* The H2 law, term by term as in DESIGN.md section 3 (the formulas are in fw_h2.h). */
#include "firmware/fw_h2.h"

#include <math.h>

static fw_mat2 mat_j(float c, float s, float l) {
  fw_mat2 j;
  j.a11 = c;
  j.a12 = -l * s;
  j.a21 = s;
  j.a22 = l * c;
  return j;
}

/* K = J^-1 = [[c, s], [-s/L, c/L]] (det J = L > 0, guaranteed by the params bounds). */
static fw_mat2 mat_k(float c, float s, float l) {
  fw_mat2 k;
  k.a11 = c;
  k.a12 = s;
  k.a21 = -s / l;
  k.a22 = c / l;
  return k;
}

void fw_h2_matrices(const fw_model* m, float theta, float omega, fw_mat2* h_p, fw_mat2* c_p) {
  const float c = cosf(theta);
  const float s = sinf(theta);
  const float l = m->lookahead;
  const fw_mat2 k = mat_k(c, s, l);
  const fw_mat2 kt = fw_mat2_transpose(k);
  fw_mat2 jdot;
  fw_mat2 kdot;
  fw_mat2 ktm;
  fw_mat2 vbar;
  /* Jdot = omega dJ/dtheta */
  jdot.a11 = -omega * s;
  jdot.a12 = -omega * l * c;
  jdot.a21 = omega * c;
  jdot.a22 = -omega * l * s;
  kdot = fw_mat2_scale(fw_mat2_mul(fw_mat2_mul(k, jdot), k), -1.0f);
  /* K^T Mbar with Mbar diagonal: scale the columns of K^T. */
  ktm.a11 = kt.a11 * m->mbar_v;
  ktm.a12 = kt.a12 * m->mbar_w;
  ktm.a21 = kt.a21 * m->mbar_v;
  ktm.a22 = kt.a22 * m->mbar_w;
  vbar.a11 = 0.0f;
  vbar.a12 = -m->mass_d * omega;
  vbar.a21 = m->mass_d * omega;
  vbar.a22 = 0.0f;
  *h_p = fw_mat2_mul(ktm, k);
  *c_p = fw_mat2_add(fw_mat2_mul(ktm, kdot), fw_mat2_mul(fw_mat2_mul(kt, vbar), k));
}

void fw_h2_law(const fw_model* m, const fw_h2_gains* g, const fw_kin* x, const fw_ref* ref,
               fw_h2_out* out) {
  const float c = cosf(x->theta);
  const float s = sinf(x->theta);
  const float l = m->lookahead;
  const float r = m->wheel_radius;
  const float rr = m->half_track;
  const fw_mat2 j = mat_j(c, s, l);
  const float nu[2] = {x->v, x->omega};
  fw_mat2 phi;
  fw_mat2 h_p;
  fw_mat2 c_p;
  float phi_pt[2];
  float phi_ptd[2];
  float acc_term[2];
  float vel_term[2];
  float h_acc[2];
  float c_vel[2];
  float q[2];
  float k_s;
  uint8_t clipped = 0;
  int i;

  phi.a11 = g->phi11;
  phi.a12 = g->phi12;
  phi.a21 = g->phi12;
  phi.a22 = g->phi22;

  out->p[0] = x->x + l * c;
  out->p[1] = x->y + l * s;
  fw_mat2_vec(j, nu, out->pdot);
  for (i = 0; i < 2; ++i) {
    out->pt[i] = out->p[i] - ref->p[i];
    out->ptd[i] = out->pdot[i] - ref->v[i];
  }
  fw_mat2_vec(phi, out->pt, phi_pt);
  fw_mat2_vec(phi, out->ptd, phi_ptd);
  for (i = 0; i < 2; ++i) {
    out->s[i] = g->eta * out->ptd[i] + phi_pt[i];
    acc_term[i] = ref->a[i] - phi_ptd[i] / g->eta;
    vel_term[i] = ref->v[i] - phi_pt[i] / g->eta;
  }

  fw_h2_matrices(m, x->theta, x->omega, &h_p, &c_p);
  fw_mat2_vec(h_p, acc_term, h_acc);
  fw_mat2_vec(c_p, vel_term, c_vel);
  k_s = 1.0f / (g->alpha2 * g->alpha2 * g->eta);
  for (i = 0; i < 2; ++i) {
    out->force[i] = h_acc[i] + c_vel[i] - k_s * out->s[i];
  }

  /* Q = J^T F: the generalised force along the heading [N] and the yaw torque [N m]. */
  fw_mat2_vec(fw_mat2_transpose(j), out->force, q);
  out->tau_right = 0.5f * r * (q[0] + q[1] / rr);
  out->tau_left = 0.5f * r * (q[0] - q[1] / rr);

  out->omega_right = (x->v + rr * x->omega) / r;
  out->omega_left = (x->v - rr * x->omega) / r;
  out->u_right = m->volts_per_nm * out->tau_right + m->volts_per_radps * out->omega_right;
  out->u_left = m->volts_per_nm * out->tau_left + m->volts_per_radps * out->omega_left;
  out->volts_right = fw_saturate(out->u_right, m->v_supply, &clipped);
  out->volts_left = fw_saturate(out->u_left, m->v_supply, &clipped);
  out->saturated = clipped;
}
