/* Odometry + INS heading fusion (complementary filter with gyro bias), model-based velocity
 * observers driven by the applied volts. */
#include "firmware/fw_estimator.h"

#include "robotlink/messages.h"

#include <math.h>
#include <stddef.h>

void fw_est_init(fw_estimator* est, int32_t enc_left, int32_t enc_right) {
  est->kin.x = 0.0f;
  est->kin.y = 0.0f;
  est->kin.theta = 0.0f;
  est->kin.v = 0.0f;
  est->kin.omega = 0.0f;
  est->obs_d[0] = 0.0f;
  est->obs_d[1] = 0.0f;
  est->obs_b[0] = 0.0f;
  est->obs_b[1] = 0.0f;
  est->gyro_bias = 0.0f;
  est->theta_odo = 0.0f;
  est->enc[0] = enc_left;
  est->enc[1] = enc_right;
  est->ins.yaw_rad = 0.0f;
  est->ins.yaw_rate_radps = 0.0f;
  est->ins.ax_mps2 = 0.0f;
  est->ins.ay_mps2 = 0.0f;
  est->ins.valid = 0;
  /* Never moved since init: at rest at once (fw_init reads the encoder baseline with the
   * motors at 0 V), so the heading holds and the bias is learned from the first tick. */
  est->rest_ms = (uint8_t)FW_REST_MS;
  est->bias_n = 0;
  est->driven = 0;
  est->yaw_offset = 0.0f;
  est->yaw_d[0] = 0.0f;
  est->yaw_d[1] = 0.0f;
  est->rejoin_sum = 0.0f;
  est->yaw_n = 0;
  est->yaw_hist = 0;
  est->ins_miss_ms = 0;
  est->ins_lost = 0;
  est->rejoin_n = 0;
  est->rejoin_ms = 0;
  est->event = 0;
  est->event_arg = 0;
  est->event_detail = 0;
}

void fw_est_reset_pose(fw_estimator* est) {
  /* The INS frame stays where it is: the offset to the new frame is the old one plus the
   * heading that becomes 0 (so do the stored innovations d = y - heading). */
  est->yaw_offset = fw_wrap_angle(est->yaw_offset + est->kin.theta);
  est->yaw_d[0] = fw_wrap_angle(est->yaw_d[0] + est->kin.theta);
  est->yaw_d[1] = fw_wrap_angle(est->yaw_d[1] + est->kin.theta);
  est->kin.x = 0.0f;
  est->kin.y = 0.0f;
  est->kin.theta = 0.0f;
  est->theta_odo = 0.0f;
}

static float lowpass(float y, float x, float a) {
  return y + a * (x - y);
}

/* The model's accelerations (vdot, omegadot) at the estimated (v, omega) with the volts
 * applied over the step (header comment); 0, 0 without a model or volts. */
static void model_accel(const fw_model* m, const fw_kin* k, const float volts[2], float acc[2]) {
  acc[0] = 0.0f;
  acc[1] = 0.0f;
  if (m != NULL && volts != NULL && m->volts_per_nm > 0.0f && m->mbar_v > 0.0f &&
      m->mbar_w > 0.0f && m->wheel_radius > 0.0f) {
    const float r = m->wheel_radius;
    const float rr = m->half_track;
    const float w_l = (k->v - rr * k->omega) / r;
    const float w_r = (k->v + rr * k->omega) / r;
    const float tau_l = (volts[0] - m->volts_per_radps * w_l) / m->volts_per_nm;
    const float tau_r = (volts[1] - m->volts_per_radps * w_r) / m->volts_per_nm;
    acc[0] = ((tau_r + tau_l) / r + m->mass_d * k->omega * k->omega) / m->mbar_v;
    acc[1] = (rr * (tau_r - tau_l) / r - m->mass_d * k->v * k->omega) / m->mbar_w;
  }
}

/* One observer channel (header comment): *d = estimated - measured position, *z the rate,
 * *b the disturbance acceleration; dq the measured increment, acc the model's acceleration,
 * p the pole (all three at p). */
static void observe(float* d, float* z, float* b, float acc, float dq, float dt, float p) {
  const float q = 1.0f - p;
  const float l1 = 1.0f - p * p * p;
  const float l2 = 1.5f * q * q * (1.0f + p) / dt;
  const float l3 = q * q * q / (dt * dt);
  const float a = acc + *b;
  const float dm = *d + *z * dt + 0.5f * a * dt * dt - dq; /* prediction - measurement */
  *z += a * dt - l2 * dm;
  *b -= l3 * dm;
  *d = dm - l1 * dm;
}

static uint8_t add_ms(uint8_t acc, uint32_t ms) {
  const uint32_t t = (uint32_t)acc + ms;
  return (uint8_t)(t < 255u ? t : 255u);
}

static float median3(float a, float b, float c) {
  if (a > b) {
    const float t = a;
    a = b;
    b = t;
  }
  /* a <= b */
  if (c <= a) {
    return a;
  }
  return c < b ? c : b;
}

/* The yaw innovation against the offset: the median of the last three d (the newest alone
 * until three are in). Pushes d into the history. */
static float yaw_innovation(fw_estimator* est, float d) {
  float e;
  if (est->yaw_hist >= 2u) {
    e = median3(fw_wrap_angle(d - est->yaw_offset), fw_wrap_angle(est->yaw_d[0] - est->yaw_offset),
                fw_wrap_angle(est->yaw_d[1] - est->yaw_offset));
  } else {
    e = fw_wrap_angle(d - est->yaw_offset);
    ++est->yaw_hist;
  }
  est->yaw_d[1] = est->yaw_d[0];
  est->yaw_d[0] = d;
  return e;
}

static void raise_event(fw_estimator* est, uint8_t code, uint8_t arg, uint16_t detail) {
  est->event = code;
  est->event_arg = arg;
  est->event_detail = detail;
}

/* While lost: average the raw innovation e over consecutive readings; after FW_INS_REJOIN_MS
 * the INS yaw rules again (header comment). */
static void rejoin(fw_estimator* est, float e, uint32_t dt_ms) {
  est->rejoin_sum += e;
  if (est->rejoin_n < 255u) {
    est->rejoin_n = (uint8_t)(est->rejoin_n + 1u);
  }
  est->rejoin_ms = add_ms(est->rejoin_ms, dt_ms);
  if (est->rejoin_ms >= FW_INS_REJOIN_MS) {
    const float mean = est->rejoin_sum / (float)est->rejoin_n;
    const float mrad = fw_absf(mean) * 1000.0f;
    uint8_t arg = 0;
    if (fw_absf(mean) > FW_INS_REFRAME_RAD) {
      est->yaw_offset = fw_wrap_angle(est->yaw_offset + mean);
      arg = 1u;
    }
    est->ins_lost = 0;
    raise_event(est, (uint8_t)RL_EV_INS_RESTORED, arg,
                (uint16_t)(mrad < 65535.0f ? mrad + 0.5f : 65535.0f));
  }
}

void fw_est_update(fw_estimator* est, const fw_model* model, int32_t enc_left, int32_t enc_right,
                   const fw_ins_reading* ins, float dt) {
  fw_est_update_u(est, model, enc_left, enc_right, ins, NULL, dt);
}

void fw_est_update_u(fw_estimator* est, const fw_model* model, int32_t enc_left, int32_t enc_right,
                     const fw_ins_reading* ins, const float volts[2], float dt) {
  const float wo_dt = FW_VEL_OBS_RADPS * dt;
  const float pole = expf(-(wo_dt < FW_VEL_OBS_MAX_WT ? wo_dt : FW_VEL_OBS_MAX_WT));
  const float k1o = 2.0f * FW_HEADING_CROSSOVER;
  const float k2o = FW_HEADING_CROSSOVER * FW_HEADING_CROSSOVER;
  const float k1 = 2.0f * FW_YAW_CROSSOVER;
  const float k2 = FW_YAW_CROSSOVER * FW_YAW_CROSSOVER;
  /* Time, not ticks, so that "at rest" and the timeouts mean the same at every period. */
  const uint32_t dt_ms = (uint32_t)(dt * 1000.0f + 0.5f);
  const int32_t dn_l = fw_diff_i32(enc_left, est->enc[0]);
  const int32_t dn_r = fw_diff_i32(enc_right, est->enc[1]);
  const int ins_ok = ins->valid != 0u && ins->yaw_rate_radps == ins->yaw_rate_radps &&
                     ins->yaw_rad == ins->yaw_rad;
  float dphi_l = 0.0f;
  float dphi_r = 0.0f;
  float ds = 0.0f;
  float dth_odo = 0.0f;
  float dth;
  float theta_mid;
  float acc[2];
  int at_rest;

  est->enc[0] = enc_left;
  est->enc[1] = enc_right;
  est->ins = *ins;
  if (!ins_ok) {
    est->ins.valid = 0;
  }

  if (model != NULL) {
    dphi_l = (float)dn_l * model->rad_per_count;
    dphi_r = (float)dn_r * model->rad_per_count;
    ds = 0.5f * model->wheel_radius * (dphi_r + dphi_l);
    dth_odo = model->wheel_radius * (dphi_r - dphi_l) / (2.0f * model->half_track);
  }

  est->theta_odo = fw_wrap_angle(est->theta_odo + dth_odo);
  if (dn_l == 0 && dn_r == 0) {
    est->rest_ms = add_ms(est->rest_ms, dt_ms);
  } else {
    est->rest_ms = 0;
  }
  at_rest = est->rest_ms >= FW_REST_MS && !est->driven;

  /* INS watch: lost after FW_INS_TIMEOUT_MS without a reading. */
  if (ins_ok) {
    est->ins_miss_ms = 0;
  } else {
    est->ins_miss_ms = add_ms(est->ins_miss_ms, dt_ms);
    est->rejoin_n = 0;
    est->rejoin_ms = 0;
    est->rejoin_sum = 0.0f;
    if (!est->ins_lost && est->ins_miss_ms >= FW_INS_TIMEOUT_MS) {
      est->ins_lost = 1u;
      est->yaw_hist = 0;
      raise_event(est, (uint8_t)RL_EV_INS_LOST, 0, (uint16_t)est->ins_miss_ms);
    }
  }

  if (!ins_ok) {
    /* No reading this tick: the wheels alone. */
    dth = dth_odo;
  } else if (at_rest) {
    /* Standing still: the gyro reads its bias; the heading holds; the yaw offset is the
     * average of the (median-filtered) yaw readings. The running mean of the first samples
     * (weight 1/n) until it is no faster than the low-pass. */
    const uint8_t had = est->yaw_hist; /* the median needs this reading and two before it */
    const float e = yaw_innovation(est, fw_wrap_angle(ins->yaw_rad - est->kin.theta));
    float w = dt / (dt + FW_REST_BIAS_TAU_S);
    if (est->bias_n < 255u) {
      est->bias_n = (uint8_t)(est->bias_n + 1u);
    }
    if (1.0f / (float)est->bias_n > w) {
      w = 1.0f / (float)est->bias_n;
    }
    est->gyro_bias = fw_clampf(lowpass(est->gyro_bias, ins->yaw_rate_radps, w), -FW_GYRO_BIAS_MAX,
                               FW_GYRO_BIAS_MAX);
    if (est->ins_lost) {
      rejoin(est, e, dt_ms);
    } else if (had >= 2u) {
      float wy = dt / FW_YAW_ALIGN_TAU_S;
      if (est->yaw_n < 65535u) {
        est->yaw_n = (uint16_t)(est->yaw_n + 1u);
      }
      if (1.0f / (float)est->yaw_n > wy) {
        wy = 1.0f / (float)est->yaw_n;
      }
      est->yaw_offset = fw_wrap_angle(est->yaw_offset + wy * e);
    }
    dth = 0.0f;
  } else {
    float rate;
    float pred;
    rate = ins->yaw_rate_radps - est->gyro_bias;
    pred = est->kin.theta + rate * dt;
    if (!est->ins_lost && est->yaw_n >= FW_YAW_ALIGN_MIN) {
      /* The INS yaw is the absolute heading. */
      const float e = fw_clampf(yaw_innovation(est, fw_wrap_angle(ins->yaw_rad - pred)),
                                -FW_YAW_GATE_RAD, FW_YAW_GATE_RAD);
      dth = rate * dt + k1 * e * dt;
      est->gyro_bias = fw_clampf(est->gyro_bias - k2 * e * dt, -FW_GYRO_BIAS_MAX, FW_GYRO_BIAS_MAX);
    } else {
      /* Not aligned yet, or rejoining after a loss: the gyro fused with the wheels' heading
       * (innovation against the prediction, so that a rate and wheels that agree give 0). */
      const float eo = fw_wrap_angle(est->theta_odo - pred);
      dth = rate * dt + k1o * eo * dt;
      est->gyro_bias =
          fw_clampf(est->gyro_bias - k2o * eo * dt, -FW_GYRO_BIAS_MAX, FW_GYRO_BIAS_MAX);
      if (est->ins_lost) {
        rejoin(est, yaw_innovation(est, fw_wrap_angle(ins->yaw_rad - pred)), dt_ms);
      }
    }
  }

  theta_mid = est->kin.theta + 0.5f * dth;
  est->kin.x += ds * cosf(theta_mid);
  est->kin.y += ds * sinf(theta_mid);
  est->kin.theta = fw_wrap_angle(est->kin.theta + dth);
  if (!ins_ok || (!est->ins_lost && est->yaw_n >= FW_YAW_ALIGN_MIN)) {
    /* The wheels' heading restarts from the estimate whenever it is not the one fused with
     * the gyro, so that a fall-back to it never pulls the heading to a drifted wheel heading. */
    est->theta_odo = est->kin.theta;
  }
  /* The model's acceleration at the rates of the start of the step (explicit Euler), then
   * both channels corrected by what was measured over it. */
  model_accel(model, &est->kin, volts, acc);
  observe(&est->obs_d[0], &est->kin.v, &est->obs_b[0], acc[0], ds, dt, pole);
  observe(&est->obs_d[1], &est->kin.omega, &est->obs_b[1], acc[1], dth, dt, pole);
}

void fw_est_wheel_rates(const fw_estimator* est, const fw_model* model, float out[2]) {
  out[0] = 0.0f;
  out[1] = 0.0f;
  if (model != NULL && model->wheel_radius > 0.0f) {
    out[0] = (est->kin.v - model->half_track * est->kin.omega) / model->wheel_radius;
    out[1] = (est->kin.v + model->half_track * est->kin.omega) / model->wheel_radius;
  }
}
