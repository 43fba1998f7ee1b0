#include "ground/emu/robot.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>

#include "ground/metrics.hpp"

namespace ground::emu {

EmuRobot::EmuRobot(const Scenario& scenario, std::uint32_t robot_id)
    : plant_(scenario.plant,
             PlantState{scenario.start.x, scenario.start.y, scenario.start.theta, 0, 0, 0, 0}),
      // Different phases per wheel: their counts do not flip together.
      enc_left_(scenario.encoder_cpr, 0.25),
      enc_right_(scenario.encoder_cpr, 0.75),
      ins_(scenario.ins, scenario.seed * 0x9E3779B97F4A7C15ull + 3),
      fw_(std::make_unique<fw_state>()),
      at_now_(plant_.state()),
      delay_us_(std::llround(scenario.actuation_delay_ms * 1000.0)) {
  if (const double dt = static_cast<double>(kPlantPeriodUs) * 1e-6;
      plant_.max_stable_step_s() < dt) {
    throw ConfigError(fmt::format(
        "{}: plant: RK4 is stable for steps below {:.3g} ms only, the emulator steps {} ms "
        "(lower coulomb_friction_nm or raise coulomb_smoothing_radps, or use stiction_torque_nm)",
        scenario.name, plant_.max_stable_step_s() * 1e3, dt * 1e3));
  }
  hal_.ctx = this;
  hal_.micros = &EmuRobot::hal_micros;
  hal_.read_encoders = &EmuRobot::hal_read_encoders;
  hal_.read_ins = &EmuRobot::hal_read_ins;
  hal_.set_motor_volts = &EmuRobot::hal_set_motor_volts;
  hal_.uart_read = &EmuRobot::hal_uart_read;
  hal_.uart_write = &EmuRobot::hal_uart_write;
  if (scenario.controller_state == ControllerState::kTruth)
    hal_.estimate_hook = &EmuRobot::hal_estimate_truth;
  std::memset(fw_.get(), 0, sizeof(fw_state));
  fw_init(fw_.get(), &hal_, robot_id);
  odom_origin_ = scenario.start;
  pose_resets_ = fw_get_stats(fw_.get())->pose_resets;
}

EmuRobot::~EmuRobot() = default;

void EmuRobot::deliver(std::span<const std::uint8_t> bytes) {
  if (rx_pos_ == rx_.size()) {
    rx_.clear();
    rx_pos_ = 0;
  }
  rx_.insert(rx_.end(), bytes.begin(), bytes.end());
}

void EmuRobot::step(Micros now) {
  now_ = now;
  fw_service(fw_.get());
  follow_pose_resets();
  // The truth of `now`: the state the firmware's sensors read and its reference was computed
  // for, before the plant moves on to now + 1 ms.
  at_now_ = plant_.state();
  if (delay_us_ == 0) {
    const double dt = static_cast<double>(kPlantPeriodUs) * 1e-6;
    plant_.step(dt, volts_[0] + disturbance_[0], volts_[1] + disturbance_[1]);
    ins_.integrate(at_now_, plant_.state(), dt);
    return;
  }
  // Delayed: commands reach the plant at their due time, inside the step if need be.
  Micros t = now;
  const Micros end = now + kPlantPeriodUs;
  while (true) {
    while (!pending_.empty() && pending_.front().due <= t) {
      applied_[0] = pending_.front().left;
      applied_[1] = pending_.front().right;
      pending_.pop_front();
    }
    const Micros next = pending_.empty() ? end : std::min(end, pending_.front().due);
    const PlantState before = plant_.state();
    const double dt = static_cast<double>(next - t) * 1e-6;
    plant_.step(dt, applied_[0] + disturbance_[0], applied_[1] + disturbance_[1]);
    ins_.integrate(before, plant_.state(), dt);
    t = next;
    if (t >= end) break;
  }
}

void EmuRobot::follow_pose_resets() {
  if (const std::uint16_t resets = fw_get_stats(fw_.get())->pose_resets; resets != pose_resets_) {
    // The firmware's odometry restarted at (0, 0, 0) here (an accepted HELLO).
    pose_resets_ = resets;
    const PlantState& s = plant_.state();
    odom_origin_ = Pose2{s.x_m, s.y_m, s.theta_rad};
  }
}

std::vector<std::uint8_t> EmuRobot::take_tx() {
  std::vector<std::uint8_t> out;
  out.swap(tx_);
  return out;
}

Truth EmuRobot::truth() const {
  Truth t;
  const PlantState& s = at_now_;
  t.t_s = static_cast<double>(now_) / 1e6;
  // World -> odometry frame: q = R(-theta0) (w - A0).
  const double c0 = std::cos(odom_origin_.theta), s0 = std::sin(odom_origin_.theta);
  const double dx = s.x_m - odom_origin_.x, dy = s.y_m - odom_origin_.y;
  t.x = c0 * dx + s0 * dy;
  t.y = -s0 * dx + c0 * dy;
  t.theta = s.theta_rad - odom_origin_.theta;
  t.v = s.v_mps;
  t.omega = s.omega_radps;
  const double L = fw_->model.lookahead;
  const Eigen::Vector2d c = controlled_point(t.x, t.y, t.theta, L);
  t.cx = c.x();
  t.cy = c.y();
  float p[2] = {0, 0};
  float tt = 0;
  // The firmware's reference is that of its last control tick: it pairs with the state only at
  // that instant (between ticks there is no reference of this instant).
  if (fw_->last_tick_us == static_cast<std::uint32_t>(now_) &&
      fw_current_reference(fw_.get(), p, &tt) != 0) {
    t.has_ref = true;
    t.ref_x = p[0];
    t.ref_y = p[1];
    t.traj_time_s = tt;
    t.err_m = std::hypot(t.cx - t.ref_x, t.cy - t.ref_y);
  }
  t.volts_left = volts_[0];
  t.volts_right = volts_[1];
  return t;
}

bool EmuRobot::ticked_now() const {
  return fw_->last_tick_us == static_cast<std::uint32_t>(now_);
}

std::vector<std::uint8_t> encode_truth(const Truth& t) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  return runlog::encode_truth({t.t_s, t.x, t.y, t.theta, t.v, t.omega, t.cx, t.cy,
                               t.has_ref ? t.ref_x : nan, t.has_ref ? t.ref_y : nan});
}

bool decode_truth(std::span<const std::uint8_t> payload, Truth& out) {
  runlog::TruthValues v;
  if (!runlog::decode_truth(payload, v)) return false;
  out = Truth{};
  out.t_s = v.t_s;
  out.x = v.x;
  out.y = v.y;
  out.theta = v.theta;
  out.v = v.v;
  out.omega = v.omega;
  out.cx = v.cx;
  out.cy = v.cy;
  out.has_ref = !std::isnan(v.ref_x);
  if (out.has_ref) {
    out.ref_x = v.ref_x;
    out.ref_y = v.ref_y;
    out.err_m = std::hypot(out.cx - out.ref_x, out.cy - out.ref_y);
  }
  return true;
}

std::uint32_t EmuRobot::hal_micros(void* ctx) {
  return static_cast<std::uint32_t>(static_cast<EmuRobot*>(ctx)->now_);
}

void EmuRobot::hal_read_encoders(void* ctx, std::int32_t* left, std::int32_t* right) {
  auto* self = static_cast<EmuRobot*>(ctx);
  const EncoderCounts c = read_encoders(self->plant_, self->enc_left_, self->enc_right_);
  *left = c.left;
  *right = c.right;
}

void EmuRobot::hal_read_ins(void* ctx, fw_ins_reading* out) {
  auto* self = static_cast<EmuRobot*>(ctx);
  const InsReading r = self->ins_.read(self->plant_);
  out->yaw_rad = r.yaw_rad;
  out->yaw_rate_radps = r.yaw_rate_radps;
  out->ax_mps2 = r.ax_mps2;
  out->ay_mps2 = r.ay_mps2;
  out->valid = r.valid;
}

void EmuRobot::hal_set_motor_volts(void* ctx, float left, float right) {
  auto* self = static_cast<EmuRobot*>(ctx);
  self->volts_[0] = left;
  self->volts_[1] = right;
  if (self->delay_us_ > 0) self->pending_.push_back({self->now_ + self->delay_us_, left, right});
}

void EmuRobot::hal_estimate_truth(void* ctx, fw_kin* estimate) {
  auto* self = static_cast<EmuRobot*>(ctx);
  // Inside fw_service at now_: the plant is still at now_, and a HELLO accepted earlier in this
  // same service call has already moved the odometry's origin.
  self->follow_pose_resets();
  const PlantState& s = self->plant_.state();
  const Pose2& o = self->odom_origin_;
  const double c0 = std::cos(o.theta), s0 = std::sin(o.theta);
  const double dx = s.x_m - o.x, dy = s.y_m - o.y;
  estimate->x = static_cast<float>(c0 * dx + s0 * dy);
  estimate->y = static_cast<float>(-s0 * dx + c0 * dy);
  estimate->theta =
      static_cast<float>(std::remainder(s.theta_rad - o.theta, 2.0 * std::numbers::pi));
  estimate->v = static_cast<float>(s.v_mps);
  estimate->omega = static_cast<float>(s.omega_radps);
}

std::size_t EmuRobot::hal_uart_read(void* ctx, std::uint8_t* buf, std::size_t max) {
  auto* self = static_cast<EmuRobot*>(ctx);
  const std::size_t n = std::min(max, self->rx_.size() - self->rx_pos_);
  if (n == 0) return 0;  // rx_ may be empty: memcpy from its null data() is undefined
  std::memcpy(buf, self->rx_.data() + self->rx_pos_, n);
  self->rx_pos_ += n;
  return n;
}

std::size_t EmuRobot::hal_uart_write(void* ctx, const std::uint8_t* buf, std::size_t len) {
  auto* self = static_cast<EmuRobot*>(ctx);
  self->tx_.insert(self->tx_.end(), buf, buf + len);
  return len;
}

}  // namespace ground::emu
