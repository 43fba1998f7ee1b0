/* Link handling: one function per received message type, and the senders.
 *
 * Rules (PROTOCOL.md): any valid ground->robot frame feeds the watchdog; robot->ground types
 * received by the robot are ignored silently (an echoing link must neither feed the
 * watchdog nor start a NACK ping-pong); commands are validated completely before anything
 * is applied, and answered with ACK or NACK(reason, field). */
#include <stddef.h>

#include "fw_internal.h"

/* ---- senders ---------------------------------------------------------------------------- */

int fw_send(fw_state* fw, const rl_msg* msg, int priority) {
  uint8_t frame[FW_TX_MAX_FRAME];
  const uint16_t seq = fw->tx_seq;
  const size_t n = rl_msg_encode(msg, seq, frame, sizeof frame);
  /* The seq is spent even when the frame is dropped, so that the ground counts the loss. */
  fw->tx_seq = (uint16_t)(seq + 1u);
  if (n > 0u &&
      fw_txq_push(&fw->txq, frame, (uint16_t)n, priority ? 0u : FW_TXQ_CONTROL_RESERVE)) {
    ++fw->stats.tx_frames;
    return 1;
  }
  if (priority) {
    ++fw->stats.tx_dropped_priority;
  } else {
    ++fw->stats.tx_dropped_telemetry;
  }
  return 0;
}

void fw_send_event(fw_state* fw, uint8_t code, uint8_t arg, uint16_t detail) {
  rl_msg m;
  m.type = (uint8_t)RL_MSG_EVENT;
  m.u.event.code = code;
  m.u.event.arg = arg;
  m.u.event.detail = detail;
  m.u.event.robot_time_ms = fw->time_ms;
  fw_send(fw, &m, 1);
}

void fw_send_ack(fw_state* fw, const rl_frame* f) {
  rl_msg m;
  m.type = (uint8_t)RL_MSG_ACK;
  m.u.ack.acked_seq = f->seq;
  m.u.ack.acked_type = f->type;
  fw_send(fw, &m, 1);
}

void fw_send_nack(fw_state* fw, const rl_frame* f, uint8_t reason, uint8_t field) {
  rl_msg m;
  m.type = (uint8_t)RL_MSG_NACK;
  m.u.nack.acked_seq = f->seq;
  m.u.nack.acked_type = f->type;
  m.u.nack.reason = reason;
  m.u.nack.field = field;
  ++fw->stats.nacks;
  fw_send(fw, &m, 1);
}

/* ---- helpers ---------------------------------------------------------------------------- */

static int run_active(uint8_t state) {
  return state == (uint8_t)RL_ST_ARMED || state == (uint8_t)RL_ST_RUNNING ||
         state == (uint8_t)RL_ST_STOPPING;
}

/* Configuration (params, gains, a new run) is accepted only within a session and while
 * no run is active and no emergency stop is pending. */
static int config_allowed(const fw_state* fw) {
  return fw->session && !run_active(fw->state) && fw->state != (uint8_t)RL_ST_ESTOP;
}

static void settle_idle_ready(fw_state* fw) {
  if (fw->state == (uint8_t)RL_ST_IDLE && fw->params_ok && fw->gains_ok) {
    fw->state = (uint8_t)RL_ST_READY;
  }
}

/* ---- handlers --------------------------------------------------------------------------- */

static void on_hello(fw_state* fw, const rl_frame* f, const rl_hello* h, uint32_t now) {
  rl_msg m;
  rl_hello_ack* a = &m.u.hello_ack;
  if (run_active(fw->state)) {
    /* A new session never inherits a moving trajectory: stop it; the ground retries the
     * HELLO once the robot reports STOPPED. */
    fw_begin_stop(fw, now, FW_STOP_CAUSE_HELLO, FW_DEFAULT_DECEL_MPS2);
    fw_send_nack(fw, f, (uint8_t)RL_NACK_BAD_STATE, 0xFFu);
    return;
  }
  if (h->min_version > RL_PROTOCOL_VERSION || h->max_version < RL_PROTOCOL_VERSION) {
    fw_send_nack(fw, f, (uint8_t)RL_NACK_VERSION, 0xFFu);
    return;
  }
  fw->session = 1u;
  fw->session_id = h->session_id;
  /* Leaves ESTOP and STOPPED; a new session streams its setpoints from index 0. */
  fw->state = (fw->params_ok && fw->gains_ok) ? (uint8_t)RL_ST_READY : (uint8_t)RL_ST_IDLE;
  fw_sp_reset(&fw->sp);
  m.type = (uint8_t)RL_MSG_HELLO_ACK;
  a->version = (uint8_t)RL_PROTOCOL_VERSION;
  a->fw_major = (uint8_t)FW_VERSION_MAJOR;
  a->fw_minor = (uint8_t)FW_VERSION_MINOR;
  a->fw_patch = (uint8_t)FW_VERSION_PATCH;
  a->robot_id = fw->robot_id;
  a->session_id = h->session_id;
  a->capabilities = (uint16_t)(RL_CAP_H2 | RL_CAP_KANAYAMA_PI | RL_CAP_INS | RL_CAP_ENCODERS |
                               RL_CAP_STOP_ALONG_PATH);
  a->setpoint_capacity = (uint16_t)FW_SETPOINT_CAPACITY;
  a->max_setpoints_per_frame = (uint8_t)RL_SETPOINTS_MAX;
  a->control_rate_hz = (uint8_t)FW_CONTROL_RATE_HZ;
  a->telemetry_period_ms = fw->telemetry_period_ms;
  fw_send(fw, &m, 1);
  /* First telemetry one period after the HELLO_ACK. */
  fw->next_telem_us = now + (uint32_t)fw->telemetry_period_ms * 1000u;
}

static void on_set_params(fw_state* fw, const rl_frame* f, const rl_set_params* p) {
  uint8_t field = 0xFFu;
  rl_nack_reason reason;
  if (!config_allowed(fw)) {
    fw_send_nack(fw, f, (uint8_t)RL_NACK_BAD_STATE, 0xFFu);
    return;
  }
  reason = rl_check_params(p, &field);
  if (reason != RL_NACK_NONE) {
    fw_send_nack(fw, f, (uint8_t)reason, field);
    fw_send_event(fw, (uint8_t)RL_EV_PARAM_REFUSED, f->type, field);
    return;
  }
  /* Everything checked: apply all of it. */
  fw_model_from_params(p, &fw->model);
  fw->telemetry_period_ms = p->telemetry_period_ms;
  fw->watchdog_ms = p->watchdog_ms;
  fw->params_ok = 1u;
  settle_idle_ready(fw);
  fw_send_ack(fw, f);
}

static void on_set_gains(fw_state* fw, const rl_frame* f, const rl_set_gains* g) {
  uint8_t field = 0xFFu;
  rl_nack_reason reason;
  if (!config_allowed(fw)) {
    fw_send_nack(fw, f, (uint8_t)RL_NACK_BAD_STATE, 0xFFu);
    return;
  }
  /* rl_check_gains covers the bounds, the controller code and Phi positive definite. */
  reason = rl_check_gains(g, &field);
  if (reason != RL_NACK_NONE) {
    fw_send_nack(fw, f, (uint8_t)reason, field);
    fw_send_event(fw, (uint8_t)RL_EV_PARAM_REFUSED, f->type, field);
    return;
  }
  fw->controller = g->controller;
  fw->h2.alpha2 = g->h2_alpha2;
  fw->h2.eta = g->h2_eta;
  fw->h2.phi11 = g->h2_phi11;
  fw->h2.phi12 = g->h2_phi12;
  fw->h2.phi22 = g->h2_phi22;
  fw->kan.kx = g->kan_kx;
  fw->kan.ky = g->kan_ky;
  fw->kan.ktheta = g->kan_ktheta;
  fw->kan.kp = g->pi_kp;
  fw->kan.ki = g->pi_ki;
  fw->gains_ok = 1u;
  settle_idle_ready(fw);
  fw_send_ack(fw, f);
}

static void on_setpoints(fw_state* fw, const rl_frame* f, const rl_setpoints* s) {
  uint8_t stored = 0;
  fw_sp_result r;
  if (fw->state == (uint8_t)RL_ST_ESTOP) {
    ++fw->stats.rx_ignored; /* the stream may still be in flight: no NACK storm */
    return;
  }
  if (!fw->session) {
    fw_send_nack(fw, f, (uint8_t)RL_NACK_BAD_STATE, 0xFFu);
    return;
  }
  r = fw_sp_push(&fw->sp, s, &stored);
  if (r == FW_SP_BAD_PERIOD) {
    fw_send_nack(fw, f, (uint8_t)RL_NACK_BAD_PERIOD, 1u /* period_ms */);
  } else if (r == FW_SP_GAP && fw->state != (uint8_t)RL_ST_STOPPED) {
    /* After a stop the tail of the old stream is still arriving: not worth an event. */
    ++fw->stats.setpoint_gaps;
    fw_send_event(fw, (uint8_t)RL_EV_SETPOINT_GAP, 0,
                  (uint16_t)(fw_sp_next_index(&fw->sp) & 0xFFFFu));
  }
}

static void on_start(fw_state* fw, const rl_frame* f, const rl_start* s, uint32_t now) {
  const rl_setpoint* s0;
  fw_ref r0;
  if (!fw->session || run_active(fw->state) || fw->state == (uint8_t)RL_ST_ESTOP) {
    fw_send_nack(fw, f, (uint8_t)RL_NACK_BAD_STATE, 0xFFu);
    return;
  }
  if (!fw->params_ok) {
    fw_send_nack(fw, f, (uint8_t)RL_NACK_NO_PARAMS, 0xFFu);
    return;
  }
  if (!fw->gains_ok) {
    fw_send_nack(fw, f, (uint8_t)RL_NACK_NO_GAINS, 0xFFu);
    return;
  }
  s0 = fw_sp_get(&fw->sp, 0);
  if (s0 == NULL || fw_sp_get(&fw->sp, 1) == NULL) {
    fw_send_nack(fw, f, (uint8_t)RL_NACK_NO_SETPOINTS, 0xFFu);
    return;
  }
  fw_sp_to_ref(s0, &r0);
  fw->state = (uint8_t)RL_ST_ARMED;
  fw->latched = 0;
  fw->run.t0_us = now + (uint32_t)s->delay_ms * 1000u;
  fw->run.traj_index = 0;
  fw->run.traj_sub_us = 0;
  fw->run.sigma = 1.0f;
  fw->run.stop_speed = 0.0f;
  fw->run.decel = FW_DEFAULT_DECEL_MPS2;
  fw->run.ref_speed = 0.0f;
  fw->run.traj_time_s = -(float)s->delay_ms * 1.0e-3f;
  fw->run.ref_p[0] = r0.p[0];
  fw->run.ref_p[1] = r0.p[1];
  fw->run.stop_cause = FW_STOP_CAUSE_COMMAND;
  fw->run.holding = 0;
  fw->run.saturated = 0;
  fw->run.sat_event_sent = 0;
  fw_kan_init(&fw->kan_state, fw->est.kin.theta);
  fw_send_ack(fw, f);
}

static void on_stop(fw_state* fw, const rl_frame* f, const rl_stop* s, uint32_t now) {
  if (s->decel_mm_s2 < FW_STOP_MIN_DECEL_MM_S2 || s->decel_mm_s2 > FW_STOP_MAX_DECEL_MM_S2) {
    fw_send_nack(fw, f, (uint8_t)RL_NACK_OUT_OF_RANGE, 0u /* decel_mm_s2 */);
    return;
  }
  /* ACK on receipt (the ground's retry timer is shorter than a stop); EVENT STOPPED and
   * state STOPPED in telemetry say when the robot is at rest. Idle states: nothing to do. */
  fw_begin_stop(fw, now, FW_STOP_CAUSE_COMMAND, (float)s->decel_mm_s2 * 1.0e-3f);
  fw_send_ack(fw, f);
}

static void on_estop(fw_state* fw, const rl_frame* f) {
  fw_set_motors(fw, 0.0f, 0.0f);
  if (fw->state != (uint8_t)RL_ST_ESTOP) {
    fw->state = (uint8_t)RL_ST_ESTOP;
    fw->run.holding = 0;
    fw->run.err[0] = 0.0f;
    fw->run.err[1] = 0.0f;
    fw_sp_reset(&fw->sp);
    fw_send_event(fw, (uint8_t)RL_EV_ESTOP, 0, 0);
  }
  fw_send_ack(fw, f);
}

static void on_ping(fw_state* fw, const rl_ping* p, uint32_t now) {
  rl_msg m;
  m.type = (uint8_t)RL_MSG_PONG;
  m.u.pong.id = p->id;
  m.u.pong.ground_time_us = p->ground_time_us;
  m.u.pong.robot_rx_us = now;
  m.u.pong.robot_tx_us = fw->hal->micros(fw->hal->ctx);
  fw_send(fw, &m, 1);
}

void fw_handle_frame(fw_state* fw, const rl_frame* f, uint32_t now) {
  rl_msg m;
  rl_status st;
  switch (f->type) {
    case RL_MSG_HELLO_ACK:
    case RL_MSG_ACK:
    case RL_MSG_NACK:
    case RL_MSG_PONG:
    case RL_MSG_TELEMETRY:
    case RL_MSG_EVENT:
      ++fw->stats.rx_ignored;
      return;
    default:
      break;
  }
  st = rl_msg_unpack(f->type, f->payload, f->payload_len, &m);
  if (st != RL_OK) {
    fw_send_nack(fw, f,
                 (uint8_t)(st == RL_E_LENGTH ? RL_NACK_BAD_LENGTH
                                             : (st == RL_E_VALUE ? RL_NACK_OUT_OF_RANGE
                                                                 : RL_NACK_UNSUPPORTED)),
                 0xFFu);
    return;
  }
  ++fw->stats.rx_frames;
  fw->last_rx_us = now;
  switch (f->type) {
    case RL_MSG_HELLO:
      on_hello(fw, f, &m.u.hello, now);
      break;
    case RL_MSG_SET_PARAMS:
      on_set_params(fw, f, &m.u.set_params);
      break;
    case RL_MSG_SET_GAINS:
      on_set_gains(fw, f, &m.u.set_gains);
      break;
    case RL_MSG_SETPOINTS:
      on_setpoints(fw, f, &m.u.setpoints);
      break;
    case RL_MSG_START:
      on_start(fw, f, &m.u.start, now);
      break;
    case RL_MSG_STOP:
      on_stop(fw, f, &m.u.stop, now);
      break;
    case RL_MSG_ESTOP:
      on_estop(fw, f);
      break;
    case RL_MSG_PING:
      on_ping(fw, &m.u.ping, now);
      break;
    case RL_MSG_HEARTBEAT:
      break; /* feeds the watchdog, above */
    default:
      fw_send_nack(fw, f, (uint8_t)RL_NACK_UNSUPPORTED, 0xFFu);
      break;
  }
}
