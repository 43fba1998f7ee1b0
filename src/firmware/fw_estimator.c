/* Odometry + INS heading fusion (complementary filter with gyro bias), low-passed rates. */
#include "firmware/fw_estimator.h"

#include <math.h>
#include <stddef.h>

void fw_est_init(fw_estimator* est, int32_t enc_left, int32_t enc_right) {
  est->kin.x = 0.0f;
  est->kin.y = 0.0f;
  est->kin.theta = 0.0f;
  est->kin.v = 0.0f;
  est->kin.omega = 0.0f;
  est->wheel_rate[0] = 0.0f;
  est->wheel_rate[1] = 0.0f;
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
}

void fw_est_reset_pose(fw_estimator* est) {
  est->kin.x = 0.0f;
  est->kin.y = 0.0f;
  est->kin.theta = 0.0f;
  est->theta_odo = 0.0f;
}

static float lowpass(float y, float x, float a) {
  return y + a * (x - y);
}

void fw_est_update(fw_estimator* est, const fw_model* model, int32_t enc_left, int32_t enc_right,
                   const fw_ins_reading* ins, float dt) {
  const float tau = 1.0f / (FW_TWO_PI * FW_VEL_LPF_HZ);
  const float a = dt / (dt + tau);
  const float k1 = 2.0f * FW_HEADING_CROSSOVER;
  const float k2 = FW_HEADING_CROSSOVER * FW_HEADING_CROSSOVER;
  const int32_t dn_l = fw_diff_i32(enc_left, est->enc[0]);
  const int32_t dn_r = fw_diff_i32(enc_right, est->enc[1]);
  const int ins_ok = ins->valid != 0u && ins->yaw_rate_radps == ins->yaw_rate_radps;
  float dphi_l = 0.0f;
  float dphi_r = 0.0f;
  float ds = 0.0f;
  float dth_odo = 0.0f;
  float dth;
  float rate;
  float theta_mid;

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
    /* Time, not ticks, so that "at rest" means the same at every control period. */
    const uint32_t dt_ms = (uint32_t)(dt * 1000.0f + 0.5f);
    const uint32_t rest = (uint32_t)est->rest_ms + dt_ms;
    est->rest_ms = (uint8_t)(rest < 255u ? rest : 255u);
  } else {
    est->rest_ms = 0;
  }

  if (ins_ok && est->rest_ms >= FW_REST_MS && !est->driven) {
    /* Standing still: the gyro reads its bias; the heading holds. The running mean of the
     * first samples (weight 1/n) until it is no faster than the low-pass: the bias is known
     * after a few ticks, not after several time constants. */
    float w = dt / (dt + FW_REST_BIAS_TAU_S);
    if (est->bias_n < 255u) {
      est->bias_n = (uint8_t)(est->bias_n + 1u);
    }
    if (1.0f / (float)est->bias_n > w) {
      w = 1.0f / (float)est->bias_n;
    }
    est->gyro_bias = fw_clampf(lowpass(est->gyro_bias, ins->yaw_rate_radps, w), -FW_GYRO_BIAS_MAX,
                               FW_GYRO_BIAS_MAX);
    rate = 0.0f;
    dth = 0.0f;
  } else if (ins_ok) {
    float e;
    rate = ins->yaw_rate_radps - est->gyro_bias;
    /* Innovation against the prediction, so that a rate and wheels that agree give e = 0. */
    e = fw_wrap_angle(est->theta_odo - (est->kin.theta + rate * dt));
    dth = rate * dt + k1 * e * dt;
    est->gyro_bias = fw_clampf(est->gyro_bias - k2 * e * dt, -FW_GYRO_BIAS_MAX, FW_GYRO_BIAS_MAX);
  } else {
    dth = dth_odo;
    rate = dth_odo / dt;
  }

  theta_mid = est->kin.theta + 0.5f * dth;
  est->kin.x += ds * cosf(theta_mid);
  est->kin.y += ds * sinf(theta_mid);
  est->kin.theta = fw_wrap_angle(est->kin.theta + dth);
  est->kin.v = lowpass(est->kin.v, ds / dt, a);
  est->kin.omega = lowpass(est->kin.omega, rate, a);
  est->wheel_rate[0] = lowpass(est->wheel_rate[0], dphi_l / dt, a);
  est->wheel_rate[1] = lowpass(est->wheel_rate[1], dphi_r / dt, a);
}
