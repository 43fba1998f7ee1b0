/* Link handling: one function per received message type, and the senders.
 *
 * Rules (PROTOCOL.md): any valid ground->robot frame feeds the watchdog; robot->ground types
 * received by the robot are ignored silently (an echoing link must neither feed the
 * watchdog nor start a NACK ping-pong); commands are validated completely before anything
 * is applied, and answered with ACK or NACK(reason, field). */
#include <stddef.h>

#include "fw_internal.h"

/* ---- senders ---------------------------------------------------------------------------- */

static int send_v(fw_state* fw, const rl_msg* msg, int priority, uint8_t version);

int fw_send(fw_state* fw, const rl_msg* msg, int priority) {
  return send_v(fw, msg, priority, (uint8_t)RL_PROTOCOL_VERSION);
}

static int send_v(fw_state* fw, const rl_msg* msg, int priority, uint8_t version) {
  /* Pack into a buffer sized for the robot's own messages (not rl_msg_encode's
   * RL_MAX_PAYLOAD one): on the dsPIC every stack byte counts. */
  uint8_t payload[FW_TELEMETRY_PAYLOAD];
  uint8_t frame[FW_TX_MAX_FRAME];
  const uint16_t seq = fw->tx_seq;
  size_t len = 0;
  size_t n = 0;
  if (rl_msg_pack(msg, payload, sizeof payload, &len) == RL_OK) {
    n = rl_frame_encode_v(version, msg->type, seq, payload, len, frame, sizeof frame);
  }
  /* The seq is spent even when the frame is dropped, so that the ground counts the loss. */
  fw->tx_seq = (uint16_t)(seq + 1u);
  if (n > 0u && fw_txq_push(&fw->txq, frame, (uint16_t)n, priority ? 0u : FW_TXQ_CONTROL_RESERVE)) {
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
  fw_event_queue* q = &fw->events;
  if (q->count >= FW_EVENT_QUEUE) {
    ++fw->stats.tx_dropped_priority;
    return;
  }
  q->code[q->count] = code;
  q->arg[q->count] = arg;
  q->detail[q->count] = detail;
  q->count = (uint8_t)(q->count + 1u);
}

void fw_flush_events(fw_state* fw) {
  fw_event_queue* q = &fw->events;
  rl_msg m;
  uint8_t i;
  for (i = 0; i < q->count; ++i) {
    m.type = (uint8_t)RL_MSG_EVENT;
    m.u.event.code = q->code[i];
    m.u.event.arg = q->arg[i];
    m.u.event.detail = q->detail[i];
    m.u.event.robot_time_ms = fw->time_ms;
    fw_send(fw, &m, 1);
  }
  q->count = 0;
}

void fw_send_ack(fw_state* fw, rl_msg* m, const rl_frame* f) {
  m->type = (uint8_t)RL_MSG_ACK;
  m->u.ack.acked_seq = f->seq;
  m->u.ack.acked_type = f->type;
  fw_send(fw, m, 1);
}

void fw_send_nack_v(fw_state* fw, rl_msg* m, const rl_frame* f, uint8_t reason, uint8_t field,
                    uint8_t version) {
  m->type = (uint8_t)RL_MSG_NACK;
  m->u.nack.acked_seq = f->seq;
  m->u.nack.acked_type = f->type;
  m->u.nack.reason = reason;
  m->u.nack.field = field;
  ++fw->stats.nacks;
  send_v(fw, m, 1, version);
}

void fw_send_nack(fw_state* fw, rl_msg* m, const rl_frame* f, uint8_t reason, uint8_t field) {
  fw_send_nack_v(fw, m, f, reason, field, (uint8_t)RL_PROTOCOL_VERSION);
}

/* ---- helpers ---------------------------------------------------------------------------- */

/* Configuration (params, gains, a new run) is accepted only within a session and while
 * no run is active and no emergency stop is pending. */
static int config_allowed(const fw_state* fw) {
  return fw->session && !fw_run_active(fw->state) && fw->state != (uint8_t)RL_ST_ESTOP;
}

static void settle_idle_ready(fw_state* fw) {
  if (fw->state == (uint8_t)RL_ST_IDLE && fw->params_ok && fw->gains_ok) {
    fw->state = (uint8_t)RL_ST_READY;
  }
}

/* ---- handlers --------------------------------------------------------------------------- */

/* Every handler gets the received message in *m and builds its replies (ACK, NACK, EVENT,
 * HELLO_ACK, PONG) in that same storage once it has read what it needs from it: one rl_msg
 * on the stack instead of two. */
static void on_hello(fw_state* fw, const rl_frame* f, rl_msg* m, uint32_t now) {
  const rl_hello h = m->u.hello;
  rl_hello_ack* a = &m->u.hello_ack;
  if (fw_run_active(fw->state)) {
    /* A new session never inherits a moving trajectory: stop it; the ground retries the
     * HELLO once the robot reports STOPPED. */
    fw_begin_stop(fw, now, FW_STOP_CAUSE_HELLO, FW_DEFAULT_DECEL_MPS2);
    fw_send_nack(fw, m, f, (uint8_t)RL_NACK_BAD_STATE, 0xFFu);
    return;
  }
  if (h.min_version > RL_PROTOCOL_VERSION || h.max_version < RL_PROTOCOL_VERSION) {
    /* In the HELLO's own header version: the NACK layout is the same in every version, and a
     * ground that speaks only an older one reads it (PROTOCOL.md 8.2). */
    fw_send_nack_v(fw, m, f, (uint8_t)RL_NACK_VERSION, 0xFFu, f->version);
    return;
  }
  fw->session = 1u;
  fw->session_id = h.session_id;
  /* The odometry frame of a session: its origin is the pose at the accepted HELLO. */
  fw_est_reset_pose(&fw->est);
  fw->stats.pose_resets = (uint16_t)(fw->stats.pose_resets + 1u);
  /* Leaves ESTOP and STOPPED; a new session streams its setpoints from index 0. */
  fw->state = (fw->params_ok && fw->gains_ok) ? (uint8_t)RL_ST_READY : (uint8_t)RL_ST_IDLE;
  fw_sp_reset(&fw->sp);
  m->type = (uint8_t)RL_MSG_HELLO_ACK;
  a->version = (uint8_t)RL_PROTOCOL_VERSION;
  a->fw_major = (uint8_t)FW_VERSION_MAJOR;
  a->fw_minor = (uint8_t)FW_VERSION_MINOR;
  a->fw_patch = (uint8_t)FW_VERSION_PATCH;
  a->robot_id = fw->robot_id;
  a->session_id = h.session_id;
  a->capabilities = (uint16_t)(RL_CAP_H2 | RL_CAP_H2I | RL_CAP_KANAYAMA_PI | RL_CAP_INS |
                               RL_CAP_ENCODERS | RL_CAP_STOP_ALONG_PATH);
  a->setpoint_capacity = (uint16_t)FW_SETPOINT_CAPACITY;
  a->max_setpoints_per_frame = (uint8_t)RL_SETPOINTS_MAX;
  /* 1000 / (5..50 ms) = 200..20 Hz fits a u8; rounded to the nearest Hz. */
  a->control_rate_hz = (uint8_t)((2000u / fw->control_period_ms + 1u) / 2u);
  /* Before any SET_PARAMS, the idle period the frames go at (PROTOCOL.md 8.1). */
  a->telemetry_period_ms = fw->params_ok ? fw->telemetry_period_ms : (uint16_t)FW_IDLE_TELEMETRY_MS;
  fw_send(fw, m, 1);
  /* First telemetry one period after the HELLO_ACK. */
  fw->next_telem_us = now + (uint32_t)fw->telemetry_period_ms * 1000u;
}

static void on_set_params(fw_state* fw, const rl_frame* f, rl_msg* m) {
  const rl_set_params* p = &m->u.set_params;
  uint8_t field = 0xFFu;
  rl_nack_reason reason;
  if (!config_allowed(fw)) {
    fw_send_nack(fw, m, f, (uint8_t)RL_NACK_BAD_STATE, 0xFFu);
    return;
  }
  reason = rl_check_params(p, &field);
  if (reason != RL_NACK_NONE) {
    fw_send_nack(fw, m, f, (uint8_t)reason, field);
    fw_send_event(fw, (uint8_t)RL_EV_PARAM_REFUSED, f->type, field);
    return;
  }
  /* Everything checked: apply all of it. */
  fw_model_from_params(p, &fw->model);
  fw->telemetry_period_ms = p->telemetry_period_ms;
  fw->watchdog_ms = p->watchdog_ms;
  if (p->control_period_ms != fw->control_period_ms) {
    fw_set_control_period(fw, p->control_period_ms);
  }
  fw->params_ok = 1u;
  settle_idle_ready(fw);
  fw_send_ack(fw, m, f);
}

static void on_set_gains(fw_state* fw, const rl_frame* f, rl_msg* m) {
  const rl_set_gains* g = &m->u.set_gains;
  uint8_t field = 0xFFu;
  rl_nack_reason reason;
  if (!config_allowed(fw)) {
    fw_send_nack(fw, m, f, (uint8_t)RL_NACK_BAD_STATE, 0xFFu);
    return;
  }
  /* rl_check_gains covers the bounds, the controller code and Phi positive definite. */
  reason = rl_check_gains(g, &field);
  if (reason != RL_NACK_NONE) {
    fw_send_nack(fw, m, f, (uint8_t)reason, field);
    fw_send_event(fw, (uint8_t)RL_EV_PARAM_REFUSED, f->type, field);
    return;
  }
  fw->controller = g->controller;
  fw->h2.alpha2 = g->h2_alpha2;
  fw->h2.eta = g->h2_eta;
  fw->h2.phi11 = g->h2_phi11;
  fw->h2.phi12 = g->h2_phi12;
  fw->h2.phi22 = g->h2_phi22;
  fw->h2i.ki = g->h2i_ki;
  fw->h2i.fmax = g->h2i_fmax;
  fw->kan.kx = g->kan_kx;
  fw->kan.ky = g->kan_ky;
  fw->kan.ktheta = g->kan_ktheta;
  fw->kan.kp = g->pi_kp;
  fw->kan.ki = g->pi_ki;
  fw->gains_ok = 1u;
  settle_idle_ready(fw);
  fw_send_ack(fw, m, f);
}

static void on_setpoints(fw_state* fw, const rl_frame* f, rl_msg* m) {
  const rl_setpoints* s = &m->u.setpoints;
  uint8_t stored = 0;
  uint32_t hole = 0;
  fw_sp_result r;
  if (fw->state == (uint8_t)RL_ST_ESTOP) {
    ++fw->stats.rx_ignored; /* the stream may still be in flight: no NACK storm */
    return;
  }
  if (!fw->session) {
    fw_send_nack(fw, m, f, (uint8_t)RL_NACK_BAD_STATE, 0xFFu);
    return;
  }
  r = fw_sp_push(&fw->sp, s, &stored, &hole);
  if (r == FW_SP_BAD_PERIOD) {
    fw_send_nack(fw, m, f, (uint8_t)RL_NACK_BAD_PERIOD, 1u /* period_ms */);
  } else if (r == FW_SP_GAP && fw->state != (uint8_t)RL_ST_STOPPED) {
    /* After a stop the tail of the old stream is still arriving: not worth an event.
     * The detail is the new hole's first index, which the ground resends at once. */
    ++fw->stats.setpoint_gaps;
    fw_send_event(fw, (uint8_t)RL_EV_SETPOINT_GAP, 0, (uint16_t)(hole & 0xFFFFu));
  }
}

static void on_start(fw_state* fw, const rl_frame* f, rl_msg* m, uint32_t now) {
  const rl_start* s = &m->u.start;
  const rl_setpoint* s0;
  fw_ref r0;
  if (!fw->session || fw_run_active(fw->state) || fw->state == (uint8_t)RL_ST_ESTOP) {
    fw_send_nack(fw, m, f, (uint8_t)RL_NACK_BAD_STATE, 0xFFu);
    return;
  }
  if (!fw->params_ok) {
    fw_send_nack(fw, m, f, (uint8_t)RL_NACK_NO_PARAMS, 0xFFu);
    return;
  }
  if (!fw->gains_ok) {
    fw_send_nack(fw, m, f, (uint8_t)RL_NACK_NO_GAINS, 0xFFu);
    return;
  }
  s0 = fw_sp_get(&fw->sp, 0);
  if (s0 == NULL || fw_sp_get(&fw->sp, 1) == NULL) {
    fw_send_nack(fw, m, f, (uint8_t)RL_NACK_NO_SETPOINTS, 0xFFu);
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
  if (fw->controller == (uint8_t)RL_CTRL_KANAYAMA_PI) {
    fw_kan_init(&fw->ctl.kan, fw->est.kin.theta);
  } else {
    fw_h2i_init(&fw->ctl.h2i);
  }
  fw_send_ack(fw, m, f);
}

static void on_stop(fw_state* fw, const rl_frame* f, rl_msg* m, uint32_t now) {
  const rl_stop* s = &m->u.stop;
  if (s->decel_mm_s2 < FW_STOP_MIN_DECEL_MM_S2 || s->decel_mm_s2 > FW_STOP_MAX_DECEL_MM_S2) {
    fw_send_nack(fw, m, f, (uint8_t)RL_NACK_OUT_OF_RANGE, 0u /* decel_mm_s2 */);
    return;
  }
  /* ACK on receipt (the ground's retry timer is shorter than a stop); EVENT STOPPED and
   * state STOPPED in telemetry say when the robot is at rest. Idle states: nothing to do. */
  fw_begin_stop(fw, now, FW_STOP_CAUSE_COMMAND, (float)s->decel_mm_s2 * 1.0e-3f);
  fw_send_ack(fw, m, f);
}

static void on_estop(fw_state* fw, const rl_frame* f, rl_msg* m) {
  fw_set_motors(fw, 0.0f, 0.0f);
  if (fw->state != (uint8_t)RL_ST_ESTOP) {
    fw->state = (uint8_t)RL_ST_ESTOP;
    fw->run.holding = 0;
    fw->run.err[0] = 0.0f;
    fw->run.err[1] = 0.0f;
    fw_sp_reset(&fw->sp);
    fw_send_event(fw, (uint8_t)RL_EV_ESTOP, 0, 0);
  }
  fw_send_ack(fw, m, f);
}

static void on_ping(fw_state* fw, rl_msg* m, uint32_t now) {
  const rl_ping p = m->u.ping;
  m->type = (uint8_t)RL_MSG_PONG;
  m->u.pong.id = p.id;
  m->u.pong.ground_time_us = p.ground_time_us;
  m->u.pong.robot_rx_us = now;
  m->u.pong.robot_tx_us = fw->hal->micros(fw->hal->ctx);
  fw_send(fw, m, 1);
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
    /* RL_E_VALUE is a SETPOINTS count outside 1..RL_SETPOINTS_MAX (this robot's advertised
     * max_setpoints_per_frame): NACK OUT_OF_RANGE naming field 2, `count` (PROTOCOL.md 7.7). */
    fw_send_nack(fw, &m, f,
                 (uint8_t)(st == RL_E_LENGTH
                               ? RL_NACK_BAD_LENGTH
                               : (st == RL_E_VALUE ? RL_NACK_OUT_OF_RANGE : RL_NACK_UNSUPPORTED)),
                 st == RL_E_VALUE ? 2u : 0xFFu);
    return;
  }
  ++fw->stats.rx_frames;
  fw->last_rx_us = now;
  switch (f->type) {
    case RL_MSG_HELLO:
      on_hello(fw, f, &m, now);
      break;
    case RL_MSG_SET_PARAMS:
      on_set_params(fw, f, &m);
      break;
    case RL_MSG_SET_GAINS:
      on_set_gains(fw, f, &m);
      break;
    case RL_MSG_SETPOINTS:
      on_setpoints(fw, f, &m);
      break;
    case RL_MSG_START:
      on_start(fw, f, &m, now);
      break;
    case RL_MSG_STOP:
      on_stop(fw, f, &m, now);
      break;
    case RL_MSG_ESTOP:
      on_estop(fw, f, &m);
      break;
    case RL_MSG_PING:
      on_ping(fw, &m, now);
      break;
    case RL_MSG_HEARTBEAT:
      break; /* feeds the watchdog, above */
    default:
      fw_send_nack(fw, &m, f, (uint8_t)RL_NACK_UNSUPPORTED, 0xFFu);
      break;
  }
}

/* ---- receiving ------------------------------------------------------------------------ */

void fw_link_poll(fw_state* fw, uint32_t now) {
  uint8_t chunk[FW_RX_CHUNK];
  unsigned c;
  for (c = 0; c < FW_RX_MAX_CHUNKS; ++c) {
    const size_t n = fw->hal->uart_read(fw->hal->ctx, chunk, sizeof chunk);
    size_t off = 0;
    size_t guard;
    /* Each feed either consumes the rest or returns a frame after at least one byte:
     * n + 1 rounds bound the loop. */
    for (guard = 0; off < n && guard <= n; ++guard) {
      rl_frame frame;
      int got = 0;
      off += rl_decoder_feed(&fw->dec, &chunk[off], n - off, &frame, &got);
      if (got) {
        fw_handle_frame(fw, &frame, now);
        fw_flush_events(fw); /* a burst of frames cannot overflow the event queue */
      }
    }
    if (n < sizeof chunk) {
      break;
    }
  }
}

/* ---- telemetry -------------------------------------------------------------------------- */

static int32_t traj_time_ms(const fw_state* fw) {
  if (fw->state == (uint8_t)RL_ST_ARMED) {
    return fw_to_i32(fw->run.traj_time_s * 1000.0f);
  }
  if (fw->state == (uint8_t)RL_ST_RUNNING || fw->state == (uint8_t)RL_ST_STOPPING) {
    /* Integers: exact however long the run (to 24 days). */
    return (int32_t)(fw->run.traj_index * (uint32_t)fw->sp.period_ms + fw->run.traj_sub_us / 1000u);
  }
  return 0;
}

void fw_send_telemetry(fw_state* fw) {
  rl_msg m;
  rl_telemetry* t = &m.u.telemetry;
  const fw_estimator* e = &fw->est;
  uint16_t flags = fw->latched;
  float wheel_rate[2];
  m.type = (uint8_t)RL_MSG_TELEMETRY;
  t->robot_time_ms = fw->time_ms;
  t->traj_time_ms = traj_time_ms(fw);
  t->x = fw_to_i32(e->kin.x / FW_POS_LSB_M);
  t->y = fw_to_i32(e->kin.y / FW_POS_LSB_M);
  t->theta = fw_to_i16(fw_wrap_angle(e->kin.theta) / FW_ANGLE_LSB_RAD);
  t->v = fw_to_i16(e->kin.v / FW_VEL_LSB_MPS);
  t->omega = fw_to_i16(e->kin.omega / FW_RATE_LSB_RADPS);
  t->enc_left = e->enc[0];
  t->enc_right = e->enc[1];
  fw_est_wheel_rates(e, fw->params_ok ? &fw->model : NULL, wheel_rate);
  t->wheel_rate_left = fw_to_i16(wheel_rate[0] / FW_WHEEL_LSB_RADPS);
  t->wheel_rate_right = fw_to_i16(wheel_rate[1] / FW_WHEEL_LSB_RADPS);
  t->ins_yaw = fw_to_i16(fw_wrap_angle(e->ins.yaw_rad) / FW_ANGLE_LSB_RAD);
  t->ins_yaw_rate = fw_to_i16(e->ins.yaw_rate_radps / FW_RATE_LSB_RADPS);
  t->ins_ax = fw_to_i16(e->ins.ax_mps2 / FW_ACC_LSB_MPS2);
  t->ins_ay = fw_to_i16(e->ins.ay_mps2 / FW_ACC_LSB_MPS2);
  t->volts_left = fw_to_i16(fw->run.volts[0] / FW_VOLT_LSB_V);
  t->volts_right = fw_to_i16(fw->run.volts[1] / FW_VOLT_LSB_V);
  t->err_x = fw_to_i16(fw->run.err[0] / FW_ERR_LSB_M);
  t->err_y = fw_to_i16(fw->run.err[1] / FW_ERR_LSB_M);
  t->next_index = fw_sp_next_index(&fw->sp);
  t->free_slots = fw_sp_free_slots(&fw->sp);
  t->state = fw->state;
  if (fw->params_ok) {
    flags = (uint16_t)(flags | RL_TF_PARAMS_OK);
  }
  if (fw->gains_ok) {
    flags = (uint16_t)(flags | RL_TF_GAINS_OK);
  }
  if (fw->run.saturated) {
    flags = (uint16_t)(flags | RL_TF_SATURATED);
  }
  if (fw->controller == (uint8_t)RL_CTRL_KANAYAMA_PI) {
    flags = (uint16_t)(flags | RL_TF_CTRL_KANAYAMA);
  }
  if (e->ins.valid) {
    flags = (uint16_t)(flags | RL_TF_INS_OK);
  }
  if (fw->session) {
    flags = (uint16_t)(flags | RL_TF_SESSION);
  }
  t->flags = flags;
  t->held_mask = fw_sp_held_mask(&fw->sp);
  fw_send(fw, &m, 0);
  fw->run.saturated = 0;
}
