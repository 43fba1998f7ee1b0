/* Firmware top level: scheduling, the control tick, the reference and stops.
 * Receiving, frame handling, replies and telemetry are in fw_link.c. */
#include "firmware/firmware.h"

#include <math.h>
#include <stddef.h>

#include "fw_internal.h"

/* The RAM budget, at compile time (C99 has no static_assert: a negative array size). */
typedef char fw_ram_budget_check[(sizeof(fw_state) <= FW_STATIC_RAM_BUDGET) ? 1 : -1];
/* The default control period lies in SET_PARAMS's bounds (5..50 ms). */
typedef char fw_control_period_check
    [(FW_DEFAULT_CONTROL_PERIOD_MS >= 5u && FW_DEFAULT_CONTROL_PERIOD_MS <= 50u) ? 1 : -1];
/* The TX reserve must hold at least one of every priority frame the robot can queue in a
 * burst (HELLO_ACK 28, EVENT 16, NACK 13 bytes on the wire). */
typedef char fw_txq_reserve_check[(FW_TXQ_CONTROL_RESERVE >= 57u &&
                                   FW_TXQ_SIZE >= 2u * FW_TX_MAX_FRAME + FW_TXQ_CONTROL_RESERVE)
                                      ? 1
                                      : -1];

uint32_t fw_control_period_us(const fw_state* fw) {
  return (uint32_t)fw->control_period_ms * 1000u;
}

void fw_set_control_period(fw_state* fw, uint16_t period_ms) {
  /* Only between runs (SET_PARAMS is refused while one is active): the next tick is one new
   * period after the last one (at once if that is already past). */
  fw->control_period_ms = period_ms;
  fw->next_tick_us = fw->last_tick_us + fw_control_period_us(fw);
}

int fw_run_active(uint8_t state) {
  return state == (uint8_t)RL_ST_ARMED || state == (uint8_t)RL_ST_RUNNING ||
         state == (uint8_t)RL_ST_STOPPING;
}

void fw_init(fw_state* fw, const fw_hal* hal, uint32_t robot_id) {
  unsigned char* bytes = (unsigned char*)fw;
  size_t i;
  uint32_t now;
  int32_t enc_l = 0;
  int32_t enc_r = 0;
  /* Zero everything first (all-zero bits are 0.0f and null on every target we build for),
   * then set what is not zero. */
  for (i = 0; i < sizeof *fw; ++i) {
    bytes[i] = 0;
  }
  fw->hal = hal;
  fw->robot_id = robot_id;
  fw->state = (uint8_t)RL_ST_IDLE;
  fw->controller = (uint8_t)RL_CTRL_H2;
  fw->telemetry_period_ms = FW_DEFAULT_TELEMETRY_MS;
  fw->watchdog_ms = FW_DEFAULT_WATCHDOG_MS;
  fw->control_period_ms = FW_DEFAULT_CONTROL_PERIOD_MS;
  rl_decoder_init(&fw->dec);
  fw_sp_reset(&fw->sp);
  fw_txq_init(&fw->txq);
  now = hal->micros(hal->ctx);
  fw->last_tick_us = now;
  fw->next_tick_us = now + fw_control_period_us(fw);
  fw->next_telem_us = now + (uint32_t)fw->telemetry_period_ms * 1000u;
  fw->last_rx_us = now;
  fw->ms_ref_us = now;
  hal->read_encoders(hal->ctx, &enc_l, &enc_r);
  fw_est_init(&fw->est, enc_l, enc_r);
  fw_kan_init(&fw->ctl.kan, 0.0f);
  fw_set_motors(fw, 0.0f, 0.0f);
  fw_send_event(fw, (uint8_t)RL_EV_RESET, 0, 0);
  fw_flush_events(fw);
  fw_txq_drain(&fw->txq, hal);
}

void fw_set_motors(fw_state* fw, float left, float right) {
  fw->run.volts[0] = left;
  fw->run.volts[1] = right;
  fw->hal->set_motor_volts(fw->hal->ctx, left, right);
}

/* ---- stops ------------------------------------------------------------------------------ */

static void finish_stop(fw_state* fw, uint8_t timed_out) {
  fw_set_motors(fw, 0.0f, 0.0f);
  fw->state = (uint8_t)RL_ST_STOPPED;
  fw->run.sigma = 0.0f;
  fw->run.holding = 0;
  fw->run.err[0] = 0.0f;
  fw->run.err[1] = 0.0f;
  /* The run is over: the next one streams from index 0 again. */
  fw_sp_reset(&fw->sp);
  fw_send_event(fw, (uint8_t)RL_EV_STOPPED, fw->run.stop_cause, timed_out);
}

void fw_begin_stop(fw_state* fw, uint32_t now, uint8_t cause, float decel) {
  if (fw->state == (uint8_t)RL_ST_ARMED) {
    fw->run.stop_cause = cause; /* never moved: nothing to decelerate */
    finish_stop(fw, 0);
  } else if (fw->state == (uint8_t)RL_ST_RUNNING) {
    fw->state = (uint8_t)RL_ST_STOPPING;
    fw->run.stop_cause = cause;
    fw->run.decel = decel;
    fw->run.sigma = 1.0f;
    fw->run.stop_speed = fw->run.holding ? 0.0f : fw->run.ref_speed;
    fw->run.stop_start_us = now;
  } else if (fw->state == (uint8_t)RL_ST_STOPPING) {
    if (decel > fw->run.decel) {
      fw->run.decel = decel; /* a second, harder stop request wins */
    }
  }
}

/* ---- the reference ---------------------------------------------------------------------- */

static uint32_t period_us(const fw_state* fw) {
  return (uint32_t)fw->sp.period_ms * 1000u;
}

static void advance_clock(fw_state* fw, uint32_t us) {
  const uint32_t p = period_us(fw);
  if (p == 0u) {
    return;
  }
  fw->run.traj_sub_us += us;
  fw->run.traj_index += fw->run.traj_sub_us / p;
  fw->run.traj_sub_us %= p;
}

static void ref_at_rest(const float p[2], fw_ref* ref) {
  ref->p[0] = p[0];
  ref->p[1] = p[1];
  ref->v[0] = 0.0f;
  ref->v[1] = 0.0f;
  ref->a[0] = 0.0f;
  ref->a[1] = 0.0f;
}

static void hold_sample(fw_state* fw, const rl_setpoint* s, fw_ref* ref) {
  fw_ref r;
  fw_sp_to_ref(s, &r);
  ref_at_rest(r.p, ref);
  fw->run.holding = 1u;
}

/* Reference at the trajectory clock (unscaled): interpolated, or held at the end of the
 * trajectory, or held at the last received sample on an underrun. */
static void evaluate_reference(fw_state* fw, uint32_t now, fw_ref* ref) {
  const rl_setpoint* a;
  const rl_setpoint* b;
  if (fw->run.holding) {
    ref_at_rest(fw->run.ref_p, ref);
    return;
  }
  if (fw->sp.end_known && fw->run.traj_index >= fw->sp.end_index) {
    fw->run.traj_index = fw->sp.end_index;
    fw->run.traj_sub_us = 0;
    a = fw_sp_get(&fw->sp, fw->sp.end_index);
    if (a != NULL) {
      hold_sample(fw, a, ref);
    } else {
      ref_at_rest(fw->run.ref_p, ref);
      fw->run.holding = 1u;
    }
    if ((fw->latched & RL_TF_TRAJ_DONE) == 0u) {
      fw->latched = (uint16_t)(fw->latched | RL_TF_TRAJ_DONE);
      fw_send_event(fw, (uint8_t)RL_EV_TRAJ_DONE, 0, 0);
    }
    return;
  }
  a = fw_sp_get(&fw->sp, fw->run.traj_index);
  b = fw_sp_get(&fw->sp, fw->run.traj_index + 1u);
  if (a != NULL && b != NULL) {
    const float h = (float)fw->sp.period_ms * 1.0e-3f;
    const float u = (float)fw->run.traj_sub_us / (float)period_us(fw);
    fw_sp_interpolate(a, b, h, u, ref);
    return;
  }
  /* Underrun: the reference needs a sample not received yet. Hold the last one held. */
  if (fw->sp.contig > 0u) {
    const uint32_t last = fw_sp_next_index(&fw->sp) - 1u;
    if (last < fw->run.traj_index) {
      fw->run.traj_index = last;
      fw->run.traj_sub_us = 0;
    }
    hold_sample(fw, fw_sp_get(&fw->sp, last), ref);
  } else {
    ref_at_rest(fw->run.ref_p, ref);
    fw->run.holding = 1u;
  }
  if (fw->state == (uint8_t)RL_ST_RUNNING) {
    fw->latched = (uint16_t)(fw->latched | RL_TF_UNDERRUN);
    fw_begin_stop(fw, now, FW_STOP_CAUSE_UNDERRUN, FW_DEFAULT_DECEL_MPS2);
    fw_send_event(fw, (uint8_t)RL_EV_UNDERRUN_STOP, 0,
                  (uint16_t)(fw_sp_next_index(&fw->sp) & 0xFFFFu));
  }
}

/* Time scaling of a stop: tau advances at sigma, the reference speed sigma |pdot_r(tau)|
 * follows the allowed speed, which falls at decel; pdot = sigma pdot_r,
 * pddot = sigma^2 pddot_r + sigmadot pdot_r. */
static void scale_reference(fw_state* fw, fw_ref* ref, float dt) {
  const float speed = sqrtf(ref->v[0] * ref->v[0] + ref->v[1] * ref->v[1]);
  const float sigma = fw->run.sigma;
  float next;
  float sigma_dot;
  int i;
  fw->run.stop_speed -= fw->run.decel * dt;
  if (fw->run.stop_speed <= 0.0f) {
    fw->run.stop_speed = 0.0f;
    next = 0.0f;
  } else if (speed * sigma > fw->run.stop_speed) {
    next = fw->run.stop_speed / speed;
  } else {
    next = sigma; /* slower than allowed already (sigma never rises) */
  }
  sigma_dot = (next - sigma) / dt;
  for (i = 0; i < 2; ++i) {
    ref->a[i] = next * next * ref->a[i] + sigma_dot * ref->v[i];
    ref->v[i] = next * ref->v[i];
  }
  fw->run.sigma = next;
  if (next <= 0.0f) {
    fw->run.holding = 1u; /* at rest on the path: hold this point */
  }
}

/* ---- the control tick ------------------------------------------------------------------- */

static void apply_controller(fw_state* fw, const fw_ref* ref, float dt) {
  const fw_kin* x = &fw->est.kin;
  float p[2];
  float vl;
  float vr;
  uint8_t saturated;
  if (fw->controller == (uint8_t)RL_CTRL_KANAYAMA_PI) {
    fw_kan_out out;
    float wheel_rate[2];
    fw_est_wheel_rates(&fw->est, &fw->model, wheel_rate);
    fw_kan_step(&fw->model, &fw->kan, x, wheel_rate, ref, dt, &fw->ctl.kan, &out);
    p[0] = x->x + fw->model.lookahead * cosf(x->theta);
    p[1] = x->y + fw->model.lookahead * sinf(x->theta);
    vl = out.volts_left;
    vr = out.volts_right;
    saturated = out.saturated;
  } else {
    fw_h2_out out;
    if (fw->controller == (uint8_t)RL_CTRL_H2I) {
      /* The integral runs while RUNNING only: not at rest before trajectory time 0 (where it
       * would only wind up against static friction) nor while stopping (held). */
      fw_h2i_step(&fw->model, &fw->h2, &fw->h2i, x, ref, dt, fw->state == (uint8_t)RL_ST_RUNNING,
                  &fw->ctl.h2i, &out);
    } else {
      fw_h2_law(&fw->model, &fw->h2, x, ref, &out);
    }
    p[0] = out.p[0];
    p[1] = out.p[1];
    vl = out.volts_left;
    vr = out.volts_right;
    saturated = out.saturated;
  }
  fw->run.err[0] = p[0] - ref->p[0];
  fw->run.err[1] = p[1] - ref->p[1];
  fw->run.ref_p[0] = ref->p[0];
  fw->run.ref_p[1] = ref->p[1];
  fw->run.ref_speed = sqrtf(ref->v[0] * ref->v[0] + ref->v[1] * ref->v[1]);
  if (saturated) {
    fw->run.saturated = 1u;
    ++fw->stats.saturated_ticks;
    if (!fw->run.sat_event_sent) {
      fw->run.sat_event_sent = 1u;
      fw_send_event(fw, (uint8_t)RL_EV_SATURATION, 0, 0);
    }
  }
  fw_set_motors(fw, vl, vr);
}

static void run_tick(fw_state* fw, uint32_t now, uint32_t dt_us, float dt) {
  fw_ref ref;
  if (fw->state == (uint8_t)RL_ST_ARMED) {
    if (!fw_time_reached(now, fw->run.t0_us)) {
      /* Waiting for trajectory time 0: hold the first sample. */
      const rl_setpoint* s0 = fw_sp_get(&fw->sp, 0);
      fw_ref r0;
      if (s0 != NULL) {
        fw_sp_to_ref(s0, &r0);
      } else {
        r0.p[0] = fw->run.ref_p[0];
        r0.p[1] = fw->run.ref_p[1];
      }
      ref_at_rest(r0.p, &ref);
      fw->run.traj_time_s = -(float)(uint32_t)(fw->run.t0_us - now) * 1.0e-6f;
      apply_controller(fw, &ref, dt);
      return;
    }
    fw->state = (uint8_t)RL_ST_RUNNING;
    fw->run.traj_index = 0;
    fw->run.traj_sub_us = 0;
    advance_clock(fw, (uint32_t)(now - fw->run.t0_us));
    fw_send_event(fw, (uint8_t)RL_EV_STARTED, 0, 0);
  } else if (!fw->run.holding) {
    if (fw->state == (uint8_t)RL_ST_RUNNING) {
      advance_clock(fw, dt_us);
    } else {
      advance_clock(fw, (uint32_t)(fw->run.sigma * (float)dt_us + 0.5f));
    }
  }
  evaluate_reference(fw, now, &ref);
  if (fw->state == (uint8_t)RL_ST_STOPPING && !fw->run.holding) {
    scale_reference(fw, &ref, dt);
  }
  fw->run.traj_time_s = (float)fw->run.traj_index * ((float)fw->sp.period_ms * 1.0e-3f) +
                        (float)fw->run.traj_sub_us * 1.0e-6f;
  fw_sp_release_before(&fw->sp, fw->run.traj_index);
  apply_controller(fw, &ref, dt);
  if (fw->state == (uint8_t)RL_ST_STOPPING) {
    const fw_kin* x = &fw->est.kin;
    if (fw->run.holding && fw_absf(x->v) < FW_REST_SPEED_MPS &&
        fw_absf(x->omega) < FW_REST_RATE_RADPS) {
      finish_stop(fw, 0);
    } else if ((uint32_t)(now - fw->run.stop_start_us) >= FW_STOP_TIMEOUT_US) {
      finish_stop(fw, 1u);
    }
  }
}

static void control_tick(fw_state* fw, uint32_t now) {
  const fw_hal* hal = fw->hal;
  const uint32_t period = fw_control_period_us(fw);
  uint32_t dt_us = (uint32_t)(now - fw->last_tick_us);
  int32_t enc_l = fw->est.enc[0];
  int32_t enc_r = fw->est.enc[1];
  fw_ins_reading ins;
  float dt;
  if (dt_us < 1u) {
    dt_us = 1u;
  } else if (dt_us > FW_MAX_TICK_DT_PERIODS * period) {
    dt_us = FW_MAX_TICK_DT_PERIODS * period;
  }
  dt = (float)dt_us * 1.0e-6f;
  fw->last_tick_us = now;
  fw->next_tick_us += period;
  if (fw_time_reached(now, fw->next_tick_us)) {
    /* More than a period late: re-base rather than run a burst of catch-up ticks. */
    fw->next_tick_us = now + period;
    ++fw->stats.control_overruns;
  }
  ++fw->stats.control_ticks;
  fw->ticked = 1u;

  ins.yaw_rad = 0.0f;
  ins.yaw_rate_radps = 0.0f;
  ins.ax_mps2 = 0.0f;
  ins.ay_mps2 = 0.0f;
  ins.valid = 0;
  hal->read_encoders(hal->ctx, &enc_l, &enc_r);
  hal->read_ins(hal->ctx, &ins);
  fw->est.driven = (uint8_t)(fw_run_active(fw->state) ? 1u : 0u);
  /* The volts the motors had over the step: the command of the last tick. */
  fw_est_update_u(&fw->est, fw->params_ok ? &fw->model : NULL, enc_l, enc_r, &ins, fw->run.volts,
                  dt);
  if (fw->est.event != 0u) { /* INS lost / restored */
    fw_send_event(fw, fw->est.event, fw->est.event_arg, fw->est.event_detail);
    fw->est.event = 0;
  }
  if (hal->estimate_hook != NULL) {
    hal->estimate_hook(hal->ctx, &fw->est.kin);
  }

  if (fw_run_active(fw->state)) {
    run_tick(fw, now, dt_us, dt);
  } else {
    fw->run.err[0] = 0.0f;
    fw->run.err[1] = 0.0f;
    fw_set_motors(fw, 0.0f, 0.0f);
  }
}

/* ---- service ---------------------------------------------------------------------------- */

static void update_time_ms(fw_state* fw, uint32_t now) {
  const uint32_t elapsed = (uint32_t)(now - fw->ms_ref_us);
  if (elapsed >= 1000u) {
    const uint32_t ms = elapsed / 1000u;
    fw->time_ms += ms;
    fw->ms_ref_us += ms * 1000u;
  }
}

void fw_service(fw_state* fw) {
  const uint32_t now = fw->hal->micros(fw->hal->ctx);
  update_time_ms(fw, now);
  fw_link_poll(fw, now);
  if ((fw->state == (uint8_t)RL_ST_ARMED || fw->state == (uint8_t)RL_ST_RUNNING) &&
      (uint32_t)(now - fw->last_rx_us) >= (uint32_t)fw->watchdog_ms * 1000u) {
    fw->latched = (uint16_t)(fw->latched | RL_TF_WATCHDOG);
    fw_send_event(fw, (uint8_t)RL_EV_WATCHDOG_STOP, 0, fw->watchdog_ms);
    fw_begin_stop(fw, now, FW_STOP_CAUSE_WATCHDOG, FW_DEFAULT_DECEL_MPS2);
  }
  if (fw_time_reached(now, fw->next_tick_us)) {
    control_tick(fw, now);
  }
  if (fw_time_reached(now, fw->next_telem_us)) {
    const uint32_t p = (uint32_t)fw->telemetry_period_ms * 1000u;
    fw->next_telem_us += p;
    if (fw_time_reached(now, fw->next_telem_us)) {
      fw->next_telem_us = now + p;
    }
    /* Until a SET_PARAMS sets the period, only the frames of the idle period go: the tick
     * at which robot time passes a multiple of it (PROTOCOL.md 8.1). The schedule itself keeps
     * the default period, so that once SET_PARAMS is applied telemetry goes on at once. */
    if (fw->session &&
        (fw->params_ok || fw->time_ms / FW_IDLE_TELEMETRY_MS !=
                              (fw->time_ms - fw->telemetry_period_ms) / FW_IDLE_TELEMETRY_MS)) {
      fw_send_telemetry(fw);
    }
  }
  fw_flush_events(fw);
  fw_txq_drain(&fw->txq, fw->hal);
}

/* ---- accessors -------------------------------------------------------------------------- */

uint8_t fw_robot_state(const fw_state* fw) {
  return fw->state;
}

int fw_current_reference(const fw_state* fw, float p_ref[2], float* traj_time_s) {
  if (!fw_run_active(fw->state)) {
    return 0;
  }
  p_ref[0] = fw->run.ref_p[0];
  p_ref[1] = fw->run.ref_p[1];
  *traj_time_s = fw->run.traj_time_s;
  return 1;
}

void fw_estimate(const fw_state* fw, fw_kin* out) {
  *out = fw->est.kin;
}

void fw_motor_volts(const fw_state* fw, float* left, float* right) {
  *left = fw->run.volts[0];
  *right = fw->run.volts[1];
}

const fw_stats* fw_get_stats(const fw_state* fw) {
  return &fw->stats;
}

const rl_decoder_stats* fw_link_stats(const fw_state* fw) {
  return &fw->dec.stats;
}
