#include "fw_harness.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

namespace fwtest {

rl_set_params make_params(const Robot& r, uint16_t telemetry_ms, uint16_t watchdog_ms,
                          uint16_t control_ms) {
  rl_set_params p{};
  p.mass_kg = static_cast<float>(r.m);
  p.inertia_kgm2 = static_cast<float>(r.ic);
  p.com_offset_m = static_cast<float>(r.d);
  p.lookahead_m = static_cast<float>(r.lookahead);
  p.wheel_radius_m = static_cast<float>(r.r);
  p.half_track_m = static_cast<float>(r.half_track);
  p.rotor_inertia_kgm2 = static_cast<float>(r.jm);
  p.motor_resistance_ohm = static_cast<float>(r.ra);
  p.torque_constant_nm_a = static_cast<float>(r.kt);
  p.backemf_constant_vs_rad = static_cast<float>(r.kb);
  p.gear_ratio = static_cast<float>(r.n);
  p.supply_voltage_v = static_cast<float>(r.v_supply);
  p.encoder_cpr = r.cpr;
  p.telemetry_period_ms = telemetry_ms;
  p.watchdog_ms = watchdog_ms;
  p.control_period_ms = control_ms;
  return p;
}

rl_set_gains make_h2_gains(float alpha2, float eta, float phi) {
  rl_set_gains g{};
  g.controller = RL_CTRL_H2;
  g.h2_alpha2 = alpha2;
  g.h2_eta = eta;
  g.h2_phi11 = phi;
  g.h2_phi12 = 0.0f;
  g.h2_phi22 = phi;
  g.kan_kx = 5.0f;
  g.kan_ky = 400.0f;
  g.kan_ktheta = 40.0f;
  g.pi_kp = 0.3f;
  g.pi_ki = 3.0f;
  return g;
}

rl_set_gains make_kanayama_gains() {
  rl_set_gains g = make_h2_gains();
  g.controller = RL_CTRL_KANAYAMA_PI;
  return g;
}

// ---- plant -------------------------------------------------------------------------------

namespace {
struct PState {
  double x, y, th, v, w, pl, pr;
};

PState deriv(const Robot& rb, const PState& s, double ul, double ur) {
  const double rot = 2.0 * rb.n * rb.n * rb.jm / (rb.r * rb.r);
  const double mv = rb.m + rot;
  const double mw = rb.ic + rb.m * rb.d * rb.d + rot * rb.half_track * rb.half_track;
  const double wr = (s.v + rb.half_track * s.w) / rb.r;
  const double wl = (s.v - rb.half_track * s.w) / rb.r;
  const double kt = rb.n * rb.kt / rb.ra;
  const double kd = rb.n * rb.n * rb.kt * rb.kb / rb.ra;
  const double tr = kt * ur - kd * wr;
  const double tl = kt * ul - kd * wl;
  PState d{};
  d.x = s.v * std::cos(s.th);
  d.y = s.v * std::sin(s.th);
  d.th = s.w;
  d.v = (rb.m * rb.d * s.w * s.w + (tr + tl) / rb.r) / mv;
  d.w = (rb.half_track * (tr - tl) / rb.r - rb.m * rb.d * s.v * s.w) / mw;
  d.pl = wl;
  d.pr = wr;
  return d;
}

PState axpy(const PState& s, double h, const PState& d) {
  return {s.x + h * d.x, s.y + h * d.y,   s.th + h * d.th, s.v + h * d.v,
          s.w + h * d.w, s.pl + h * d.pl, s.pr + h * d.pr};
}
}  // namespace

void Plant::step(double dt, double ul, double ur) {
  const PState s{x, y, theta, v, omega, phi_left, phi_right};
  const PState k1 = deriv(robot, s, ul, ur);
  const PState k2 = deriv(robot, axpy(s, dt / 2, k1), ul, ur);
  const PState k3 = deriv(robot, axpy(s, dt / 2, k2), ul, ur);
  const PState k4 = deriv(robot, axpy(s, dt, k3), ul, ur);
  auto comb = [&](double PState::*f) {
    return s.*f + dt / 6.0 * (k1.*f + 2 * k2.*f + 2 * k3.*f + k4.*f);
  };
  x = comb(&PState::x);
  y = comb(&PState::y);
  theta = comb(&PState::th);
  v = comb(&PState::v);
  omega = comb(&PState::w);
  phi_left = comb(&PState::pl);
  phi_right = comb(&PState::pr);
}

int32_t Plant::counts_left() const {
  return static_cast<int32_t>(std::floor(phi_left * robot.cpr / (2 * M_PI)));
}
int32_t Plant::counts_right() const {
  return static_cast<int32_t>(std::floor(phi_right * robot.cpr / (2 * M_PI)));
}

// ---- fake HAL ----------------------------------------------------------------------------

namespace {
FakeHal* self(void* ctx) {
  return static_cast<FakeHal*>(ctx);
}
uint32_t hal_micros(void* ctx) {
  return self(ctx)->now_us;
}
void hal_encoders(void* ctx, int32_t* l, int32_t* r) {
  *l = self(ctx)->enc_left;
  *r = self(ctx)->enc_right;
}
void hal_ins(void* ctx, fw_ins_reading* out) {
  *out = self(ctx)->ins;
}
void hal_motors(void* ctx, float l, float r) {
  self(ctx)->volts_left = l;
  self(ctx)->volts_right = r;
  ++self(ctx)->motor_calls;
}
size_t hal_read(void* ctx, uint8_t* buf, size_t max) {
  auto& q = self(ctx)->to_robot;
  size_t n = std::min(max, q.size());
  for (size_t i = 0; i < n; ++i) {
    buf[i] = q.front();
    q.pop_front();
  }
  return n;
}
size_t hal_write(void* ctx, const uint8_t* buf, size_t len) {
  auto* h = self(ctx);
  size_t n = std::min(len, h->write_limit);
  h->from_robot.insert(h->from_robot.end(), buf, buf + n);
  return n;
}
}  // namespace

FakeHal::FakeHal() {
  hal.ctx = this;
  hal.micros = hal_micros;
  hal.read_encoders = hal_encoders;
  hal.read_ins = hal_ins;
  hal.set_motor_volts = hal_motors;
  hal.uart_read = hal_read;
  hal.uart_write = hal_write;
}

rl_setpoint to_setpoint(const RefPoint& p) {
  auto r32 = [](double v) { return static_cast<int32_t>(std::lround(v)); };
  auto r16 = [](double v) { return static_cast<int16_t>(std::lround(v)); };
  rl_setpoint s{};
  s.x = r32(p.x / 1e-4);
  s.y = r32(p.y / 1e-4);
  s.vx = r16(p.vx / 1e-4);
  s.vy = r16(p.vy / 1e-4);
  s.ax = r16(p.ax / 1e-3);
  s.ay = r16(p.ay / 1e-3);
  return s;
}

// ---- harness ------------------------------------------------------------------------------

Harness::Harness(uint32_t start_us, bool plant_on, Robot robot) : with_plant(plant_on) {
  plant.robot = robot;
  hal.now_us = start_us;
  hal.ins.valid = 1;
  rl_decoder_init(&dec);
  fw_init(&fw, &hal.hal, 0xC0FFEEu);
  collect();
}

uint16_t Harness::send(const rl_msg& msg) {
  uint8_t buf[RL_MAX_FRAME];
  const uint16_t seq = seq_++;
  const size_t n = rl_msg_encode(&msg, seq, buf, sizeof buf);
  if (n == 0) throw std::runtime_error("test encode failed");
  hal.to_robot.insert(hal.to_robot.end(), buf, buf + n);
  return seq;
}

void Harness::send_bytes(const std::vector<uint8_t>& bytes) {
  hal.to_robot.insert(hal.to_robot.end(), bytes.begin(), bytes.end());
}

void Harness::collect() {
  size_t off = 0;
  const auto& b = hal.from_robot;
  if (tap && !b.empty()) tap(b);
  while (off < b.size()) {
    rl_frame f;
    int got = 0;
    off += rl_decoder_feed(&dec, b.data() + off, b.size() - off, &f, &got);
    if (got) {
      Frame fr{};
      fr.seq = f.seq;
      if (rl_msg_unpack(f.type, f.payload, f.payload_len, &fr.msg) != RL_OK) {
        throw std::runtime_error("robot sent a frame that does not unpack");
      }
      received.push_back(fr);
    }
  }
  hal.from_robot.clear();
}

void Harness::service() {
  fw_service(&fw);
  collect();
}

void Harness::run_us(uint32_t us, uint32_t step_us) {
  for (uint32_t t = 0; t < us; t += step_us) {
    if (with_plant) {
      plant.step(step_us * 1e-6, hal.volts_left, hal.volts_right);
      hal.enc_left = plant.counts_left();
      hal.enc_right = plant.counts_right();
      hal.ins.yaw_rad = static_cast<float>(std::remainder(plant.theta, 2 * M_PI));
      hal.ins.yaw_rate_radps = static_cast<float>(plant.omega);
      hal.ins.valid = 1;
    }
    hal.now_us += step_us;
    service();
  }
}

void Harness::run_until_input_read() {
  for (int i = 0; i < 100 && !hal.to_robot.empty(); ++i) run_ms(1);
}

uint16_t Harness::hello(uint8_t min_v, uint8_t max_v, uint32_t session) {
  rl_msg m{};
  m.type = RL_MSG_HELLO;
  m.u.hello.min_version = min_v;
  m.u.hello.max_version = max_v;
  m.u.hello.tool_major = 0;
  m.u.hello.tool_minor = 1;
  m.u.hello.session_id = session;
  return send(m);
}

uint16_t Harness::set_params(const rl_set_params& p) {
  rl_msg m{};
  m.type = RL_MSG_SET_PARAMS;
  m.u.set_params = p;
  return send(m);
}

uint16_t Harness::set_gains(const rl_set_gains& g) {
  rl_msg m{};
  m.type = RL_MSG_SET_GAINS;
  m.u.set_gains = g;
  return send(m);
}

uint16_t Harness::setpoints(uint32_t first, uint16_t period_ms, const std::vector<rl_setpoint>& s,
                            uint8_t flags) {
  rl_msg m{};
  m.type = RL_MSG_SETPOINTS;
  m.u.setpoints.first_index = first;
  m.u.setpoints.period_ms = period_ms;
  m.u.setpoints.count = static_cast<uint8_t>(s.size());
  m.u.setpoints.flags = flags;
  for (size_t i = 0; i < s.size() && i < RL_SETPOINTS_MAX; ++i) m.u.setpoints.samples[i] = s[i];
  return send(m);
}

uint16_t Harness::start(uint16_t delay_ms) {
  rl_msg m{};
  m.type = RL_MSG_START;
  m.u.start.delay_ms = delay_ms;
  return send(m);
}

uint16_t Harness::stop(uint16_t decel) {
  rl_msg m{};
  m.type = RL_MSG_STOP;
  m.u.stop.decel_mm_s2 = decel;
  return send(m);
}

uint16_t Harness::estop() {
  rl_msg m{};
  m.type = RL_MSG_ESTOP;
  return send(m);
}

uint16_t Harness::heartbeat() {
  rl_msg m{};
  m.type = RL_MSG_HEARTBEAT;
  m.u.heartbeat.ground_time_ms = hal.now_us / 1000u;
  return send(m);
}

void Harness::configure(const rl_set_params& p, const rl_set_gains& g) {
  const uint16_t h = hello();
  const uint16_t sp = set_params(p);
  const uint16_t sg = set_gains(g);
  run_ms(1);
  (void)h;
  if (!ack_for(sp) || !ack_for(sg)) throw std::runtime_error("configure: not acknowledged");
}

void Harness::set_trajectory(Trajectory t, uint16_t period_ms, uint32_t samples) {
  traj_ = std::move(t);
  traj_period_ms_ = period_ms;
  traj_samples_ = samples;
  sent_upto_ = 0;
  telemetry_seen_ = count_type(RL_MSG_TELEMETRY);
  // Pre-fill the whole buffer: the robot starts empty at index 0.
  const uint32_t cap = FW_SETPOINT_CAPACITY;
  while (sent_upto_ < std::min(cap, traj_samples_)) {
    std::vector<rl_setpoint> batch;
    const uint32_t first = sent_upto_;
    while (batch.size() < RL_SETPOINTS_MAX && sent_upto_ < std::min(cap, traj_samples_)) {
      batch.push_back(to_setpoint(traj_(sent_upto_ * period_ms * 1e-3)));
      ++sent_upto_;
    }
    setpoints(first, period_ms, batch, sent_upto_ == traj_samples_ ? RL_SPF_END : 0);
  }
}

void Harness::top_up() {
  auto t = last_telemetry();
  if (!t || !traj_) return;
  const uint32_t limit = std::min(t->next_index + t->free_slots, traj_samples_);
  if (t->next_index < sent_upto_ && sent_upto_ - t->next_index > FW_SETPOINT_CAPACITY) return;
  // Resend from what the robot wants (covers losses), up to its free room.
  uint32_t from = std::max(t->next_index, sent_upto_);
  while (from < limit) {
    std::vector<rl_setpoint> batch;
    const uint32_t first = from;
    while (batch.size() < RL_SETPOINTS_MAX && from < limit) {
      batch.push_back(to_setpoint(traj_(from * traj_period_ms_ * 1e-3)));
      ++from;
    }
    setpoints(first, traj_period_ms_, batch, from == traj_samples_ ? RL_SPF_END : 0);
  }
  sent_upto_ = std::max(sent_upto_, from);
}

void Harness::run_streaming_ms(uint32_t ms) {
  for (uint32_t i = 0; i < ms; ++i) {
    run_ms(1);
    const size_t n = count_type(RL_MSG_TELEMETRY);
    if (n != telemetry_seen_) {
      telemetry_seen_ = n;
      top_up();
      heartbeat();
    }
  }
}

std::optional<rl_ack> Harness::ack_for(uint16_t seq) const {
  for (const auto& f : received)
    if (f.msg.type == RL_MSG_ACK && f.msg.u.ack.acked_seq == seq) return f.msg.u.ack;
  return std::nullopt;
}

std::optional<rl_nack> Harness::nack_for(uint16_t seq) const {
  for (const auto& f : received)
    if (f.msg.type == RL_MSG_NACK && f.msg.u.nack.acked_seq == seq) return f.msg.u.nack;
  return std::nullopt;
}

std::vector<rl_event> Harness::events(uint8_t code) const {
  std::vector<rl_event> out;
  for (const auto& f : received)
    if (f.msg.type == RL_MSG_EVENT && f.msg.u.event.code == code) out.push_back(f.msg.u.event);
  return out;
}

std::vector<rl_telemetry> Harness::telemetry() const {
  std::vector<rl_telemetry> out;
  for (const auto& f : received)
    if (f.msg.type == RL_MSG_TELEMETRY) out.push_back(f.msg.u.telemetry);
  return out;
}

std::optional<rl_telemetry> Harness::last_telemetry() const {
  for (auto it = received.rbegin(); it != received.rend(); ++it)
    if (it->msg.type == RL_MSG_TELEMETRY) return it->msg.u.telemetry;
  return std::nullopt;
}

size_t Harness::count_type(uint8_t type) const {
  return static_cast<size_t>(std::count_if(received.begin(), received.end(),
                                           [&](const Frame& f) { return f.msg.type == type; }));
}

}  // namespace fwtest
