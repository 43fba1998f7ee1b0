// The robot plant: reduced dynamics + DC motors + friction, RK4 (see plant.hpp).
#include "ground/plant.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include "ground/metrics.hpp"
#include "plant_model.hpp"

namespace ground {

namespace {

template <class M>
constexpr bool kIsOptional = false;
template <class E>
constexpr bool kIsOptional<std::optional<E>> = true;

// One effect field: PlantParams holds plain values (the default turns the effect off) or
// std::optional; PlantDeviations holds std::optional (absent = off, left out of to_json()).
template <class T, class M>
void effect(jsonconf::Table<T>& t, const char* name, M T::*member, const char* unit,
            jsonconf::Range range, double off, const char* doc) {
  auto& f = t.field(name, member).unit(unit).range(range).doc(doc);
  if constexpr (!kIsOptional<M>) f.def(off);
}

// The wheel friction, declared once for both tables (the same fields in PlantParams and
// PlantDeviations: the deviations give the plant's friction, the model has none).
template <class T>
void friction_fields(jsonconf::Table<T>& t) {
  t.field("coulomb_friction_nm", &T::coulomb_friction_nm)
      .unit("N m")
      .range(0, 100)
      .def()
      .doc("Coulomb friction torque per wheel");
  t.field("viscous_friction_nms", &T::viscous_friction_nms)
      .unit("N m s/rad")
      .range(0, 100)
      .def()
      .doc("viscous friction per wheel");
  t.field("coulomb_smoothing_radps", &T::coulomb_smoothing_radps)
      .unit("rad/s")
      .positive()
      .max(100)
      .def()
      .doc("tanh width of the Coulomb friction");
}

// The effects (plant.hpp, "Effects"), declared once for both tables.
template <class T>
void effect_fields(jsonconf::Table<T>& t) {
  const jsonconf::Range positive{0, 10, true, false};
  const double none = 0;  // unused for optional members
  effect(t, "left_wheel_radius_scale", &T::left_wheel_radius_scale, "1", {0.5, 2}, 1.0,
         "left wheel radius as a fraction of the wheel radius");
  effect(t, "right_wheel_radius_scale", &T::right_wheel_radius_scale, "1", {0.5, 2}, 1.0,
         "right wheel radius as a fraction of the wheel radius");
  effect(t, "wheel_inertia_kgm2", &T::wheel_inertia_kgm2, "kg m^2", {0, 0.1}, 0.0,
         "each wheel's own spin inertia J_w (the rotor's is rotor_inertia_kgm2)");
  effect(t, "backlash_deg", &T::backlash_deg, "deg", {0, 30}, 0.0,
         "gearbox play between each motor and its wheel (total)");
  effect(t, "stiction_torque_nm", &T::stiction_torque_nm, "N m", {0, 100}, 0.0,
         "breakaway torque per wheel (>= coulomb_friction_nm): true stick-slip friction");
  effect(t, "longitudinal_friction_coefficient", &T::longitudinal_friction_coefficient, "1",
         positive, none, "tyre grip mu_x: a wheel slips beyond mu_x times its normal load");
  effect(t, "lateral_friction_coefficient", &T::lateral_friction_coefficient, "1", positive, none,
         "tyre side grip mu_y: the axle slides beyond mu_y times the wheels' load");
  effect(t, "caster_offset_m", &T::caster_offset_m, "m", {-1, 1}, none,
         "caster ahead of the axle midpoint, for the wheels' normal load (absent: none)");
  effect(t, "driver_deadband_v", &T::driver_deadband_v, "V", {0, 1000}, 0.0,
         "motor driver deadband: smaller commands give no output");
  effect(t, "pwm_bits", &T::pwm_bits, "bits", {1, 24}, none,
         "PWM duty resolution per polarity (2^bits - 1 steps of the supply)");
  effect(t, "battery_resistance_ohm", &T::battery_resistance_ohm, "ohm", {0, 100}, 0.0,
         "battery internal resistance: the supply sags by it times the battery current");
}

}  // namespace

double PlantParams::effective_mass_kg() const {
  return mass_kg +
         2.0 * gear_ratio * gear_ratio * rotor_inertia_kgm2 / (wheel_radius_m * wheel_radius_m);
}

double PlantParams::effective_inertia_kgm2() const {
  return inertia_kgm2 + mass_kg * com_offset_m * com_offset_m +
         2.0 * gear_ratio * gear_ratio * rotor_inertia_kgm2 * half_track_m * half_track_m /
             (wheel_radius_m * wheel_radius_m);
}

const jsonconf::Table<PlantParams>& PlantParams::table() {
  static const jsonconf::Table<PlantParams> t = [] {
    using P = PlantParams;
    jsonconf::Table<P> r;
    r.field("mass_kg", &P::mass_kg).unit("kg").positive().max(1000).doc("body mass m");
    r.field("inertia_kgm2", &P::inertia_kgm2)
        .unit("kg m^2")
        .positive()
        .max(100)
        .doc("yaw inertia I_c about the centre of mass");
    r.field("com_offset_m", &P::com_offset_m)
        .unit("m")
        .range(-1, 1)
        .doc("centre of mass ahead of the axle midpoint, d");
    r.field("wheel_radius_m", &P::wheel_radius_m).unit("m").positive().max(1).doc("wheel radius r");
    r.field("half_track_m", &P::half_track_m)
        .unit("m")
        .positive()
        .max(2)
        .doc("half the wheel separation R");
    r.field("rotor_inertia_kgm2", &P::rotor_inertia_kgm2)
        .unit("kg m^2")
        .range(0, 0.1)
        .doc("rotor inertia J_m of each motor");
    r.field("gear_ratio", &P::gear_ratio).unit("1").range(1, 10000).doc("gear ratio N");
    r.field("motor_resistance_ohm", &P::motor_resistance_ohm)
        .unit("ohm")
        .positive()
        .max(1000)
        .doc("armature resistance R_a");
    r.field("torque_constant_nm_a", &P::torque_constant_nm_a)
        .unit("N m/A")
        .positive()
        .max(100)
        .doc("torque constant K_T");
    r.field("backemf_constant_vs_rad", &P::backemf_constant_vs_rad)
        .unit("V s/rad")
        .positive()
        .max(100)
        .doc("back-emf constant K_b");
    r.field("supply_voltage_v", &P::supply_voltage_v)
        .unit("V")
        .positive()
        .max(1000)
        .doc("motor supply voltage (saturation)");
    r.field("left_motor_scale", &P::left_motor_scale)
        .unit("1")
        .positive()
        .max(10)
        .def()
        .doc("scale of the left motor's K_T and K_b");
    r.field("right_motor_scale", &P::right_motor_scale)
        .unit("1")
        .positive()
        .max(10)
        .def()
        .doc("scale of the right motor's K_T and K_b");
    friction_fields(r);
    effect_fields(r);
    r.check([](const P& p, const jsonconf::Where& w) { p.check_effects(w); });
    return r;
  }();
  return t;
}

void PlantParams::check_effects(const jsonconf::Where& w) const {
  if (stiction_torque_nm > 0 && stiction_torque_nm < coulomb_friction_nm) {
    w.child("stiction_torque_nm")
        .fail_value(stiction_torque_nm,
                    fmt::format("N m is below coulomb_friction_nm = {} N m (the breakaway torque "
                                "is at least the sliding one)",
                                coulomb_friction_nm));
  }
  if (backlash_deg > 0 && rotor_inertia_kgm2 <= 0) {
    w.child("backlash_deg")
        .fail_value(backlash_deg,
                    "deg needs rotor_inertia_kgm2 > 0 (the motor side turns on its own inside "
                    "the play)");
  }
  if (longitudinal_friction_coefficient) {
    const jsonconf::Where wf = w.child("longitudinal_friction_coefficient");
    if (rotor_inertia_kgm2 <= 0 && wheel_inertia_kgm2 <= 0) {
      wf.fail_value(*longitudinal_friction_coefficient,
                    "needs rotor_inertia_kgm2 or wheel_inertia_kgm2 > 0 (a slipping wheel spins "
                    "on its own inertia)");
    }
    if (backlash_deg > 0 && wheel_inertia_kgm2 <= 0) {
      wf.fail_value(*longitudinal_friction_coefficient,
                    "with backlash_deg needs wheel_inertia_kgm2 > 0 (a slipping wheel inside the "
                    "play has only its own inertia)");
    }
  }
  if (caster_offset_m) {
    const double c = *caster_offset_m;
    if (c == 0 || com_offset_m / c < 0 || com_offset_m / c >= 1) {
      w.child("caster_offset_m")
          .fail_value(c, fmt::format("m does not put the centre of mass (com_offset_m = {} m) "
                                     "between the axle and the caster",
                                     com_offset_m));
    }
  }
  if (driver_deadband_v > 0 && driver_deadband_v >= supply_voltage_v) {
    w.child("driver_deadband_v")
        .fail_value(driver_deadband_v,
                    fmt::format("V is not below supply_voltage_v = {} V", supply_voltage_v));
  }
}

double PlantParams::wheel_load_n() const {
  constexpr double kGravity = 9.81;  // [m/s^2]
  const double weight = mass_kg * kGravity;
  if (!caster_offset_m) return 0.5 * weight;
  return 0.5 * weight * (*caster_offset_m - com_offset_m) / *caster_offset_m;
}

MotorDriver PlantParams::driver() const {
  MotorDriver d;
  d.supply_voltage_v = supply_voltage_v;
  d.deadband_v = driver_deadband_v;
  d.pwm_bits = pwm_bits;
  d.battery_resistance_ohm = battery_resistance_ohm;
  return d;
}

PlantModelKind PlantParams::model_kind() const {
  if (backlash_deg > 0 || stiction_torque_nm > 0 || longitudinal_friction_coefficient ||
      lateral_friction_coefficient) {
    return PlantModelKind::kHybrid;
  }
  if (left_wheel_radius_scale != 1 || right_wheel_radius_scale != 1 || wheel_inertia_kgm2 > 0 ||
      battery_resistance_ohm > 0) {
    return PlantModelKind::kReduced;
  }
  return PlantModelKind::kRigid;
}

PlantParams PlantParams::from_robot(const RobotConfig& c) {
  PlantParams p;
  p.mass_kg = c.mass_kg;
  p.inertia_kgm2 = c.inertia_kgm2;
  p.com_offset_m = c.com_offset_m;
  p.wheel_radius_m = c.wheel_radius_m;
  p.half_track_m = c.half_track_m;
  p.rotor_inertia_kgm2 = c.motor.rotor_inertia_kgm2;
  p.gear_ratio = c.motor.gear_ratio;
  p.motor_resistance_ohm = c.motor.resistance_ohm;
  p.torque_constant_nm_a = c.motor.torque_constant_nm_a;
  p.backemf_constant_vs_rad = c.motor.backemf_constant_vs_rad;
  p.supply_voltage_v = c.motor.supply_voltage_v;
  return p;
}

void PlantParams::validate(const std::string& source) const {
  // The table holds the one definition of the ranges: run its checks on these values.
  table().read(table().to_json(*this), jsonconf::Source{source});
}

const jsonconf::Table<PlantDeviations>& PlantDeviations::table() {
  static const jsonconf::Table<PlantDeviations> t = [] {
    using D = PlantDeviations;
    jsonconf::Table<D> r;
    auto scale = [&](const char* name, double D::*m, const char* doc) {
      r.field(name, m).unit("1").range(0.1, 10).def().doc(doc);
    };
    scale("mass_scale", &D::mass_scale, "plant mass / model mass");
    scale("inertia_scale", &D::inertia_scale, "plant I_c / model I_c");
    r.field("com_offset_delta_m", &D::com_offset_delta_m)
        .unit("m")
        .range(-0.5, 0.5)
        .def()
        .doc("added to the model's centre-of-mass offset d");
    scale("wheel_radius_scale", &D::wheel_radius_scale, "plant wheel radius / model wheel radius");
    scale("half_track_scale", &D::half_track_scale, "plant half track / model half track");
    r.field("rotor_inertia_scale", &D::rotor_inertia_scale)
        .unit("1")
        .range(0, 10)
        .def()
        .doc("plant J_m / model J_m");
    scale("motor_resistance_scale", &D::motor_resistance_scale, "plant R_a / model R_a");
    scale("torque_constant_scale", &D::torque_constant_scale,
          "plant K_T, K_b / model (both motors)");
    scale("left_motor_scale", &D::left_motor_scale, "extra scale of the left motor's K_T and K_b");
    scale("right_motor_scale", &D::right_motor_scale,
          "extra scale of the right motor's K_T and K_b");
    friction_fields(r);
    effect_fields(r);
    return r;
  }();
  return t;
}

PlantParams PlantDeviations::apply(const RobotConfig& robot) const {
  PlantParams p = PlantParams::from_robot(robot);
  p.mass_kg *= mass_scale;
  p.inertia_kgm2 *= inertia_scale;
  p.com_offset_m += com_offset_delta_m;
  p.wheel_radius_m *= wheel_radius_scale;
  p.half_track_m *= half_track_scale;
  p.rotor_inertia_kgm2 *= rotor_inertia_scale;
  p.motor_resistance_ohm *= motor_resistance_scale;
  p.torque_constant_nm_a *= torque_constant_scale;
  p.backemf_constant_vs_rad *= torque_constant_scale;
  p.left_motor_scale = left_motor_scale;
  p.right_motor_scale = right_motor_scale;
  p.coulomb_friction_nm = coulomb_friction_nm;
  p.viscous_friction_nms = viscous_friction_nms;
  p.coulomb_smoothing_radps = coulomb_smoothing_radps;
  p.left_wheel_radius_scale = left_wheel_radius_scale.value_or(1.0);
  p.right_wheel_radius_scale = right_wheel_radius_scale.value_or(1.0);
  p.wheel_inertia_kgm2 = wheel_inertia_kgm2.value_or(0.0);
  p.backlash_deg = backlash_deg.value_or(0.0);
  p.stiction_torque_nm = stiction_torque_nm.value_or(0.0);
  p.longitudinal_friction_coefficient = longitudinal_friction_coefficient;
  p.lateral_friction_coefficient = lateral_friction_coefficient;
  p.caster_offset_m = caster_offset_m;
  p.driver_deadband_v = driver_deadband_v.value_or(0.0);
  p.pwm_bits = pwm_bits;
  p.battery_resistance_ohm = battery_resistance_ohm.value_or(0.0);
  return p;
}

Plant::Plant(const PlantParams& params, const PlantState& initial)
    : params_(params), state_(initial) {
  params_.validate();
  m_eff_ = params_.effective_mass_kg();
  i_eff_ = params_.effective_inertia_kgm2();
  driver_ = params_.driver();
  kind_ = params_.model_kind();
  if (kind_ == PlantModelKind::kHybrid)
    model_ = detail::make_hybrid_plant(params_, driver_, state_);
  if (kind_ == PlantModelKind::kReduced)
    model_ = detail::make_reduced_plant(params_, driver_, state_);
  if (model_) model_->write_state(state_);
}

Plant::Plant(const Plant& o)
    : params_(o.params_),
      driver_(o.driver_),
      state_(o.state_),
      kind_(o.kind_),
      model_(o.model_ ? o.model_->clone() : nullptr),
      m_eff_(o.m_eff_),
      i_eff_(o.i_eff_),
      time_s_(o.time_s_),
      applied_left_v_(o.applied_left_v_),
      applied_right_v_(o.applied_right_v_),
      saturated_(o.saturated_),
      work_j_(o.work_j_),
      friction_j_(o.friction_j_),
      electrical_j_(o.electrical_j_) {}

Plant& Plant::operator=(const Plant& o) {
  if (this != &o) *this = Plant(o);
  return *this;
}

Plant::Plant(Plant&&) noexcept = default;
Plant& Plant::operator=(Plant&&) noexcept = default;
Plant::~Plant() = default;

void Plant::set_state(const PlantState& s) {
  state_ = s;
  if (model_) {
    model_->set_state(s);
    model_->write_state(state_);
  }
}

Plant::Wheel Plant::wheel(double omega_wheel, double u, double scale) const {
  const PlantParams& p = params_;
  const double kt = p.torque_constant_nm_a * scale;
  const double kb = p.backemf_constant_vs_rad * scale;
  Wheel w;
  w.current_a = (u - p.gear_ratio * kb * omega_wheel) / p.motor_resistance_ohm;
  w.motor_nm = p.gear_ratio * kt * w.current_a;  // = (N K_T / R_a) u - (N^2 K_T K_b / R_a) omega
  w.friction_nm = p.coulomb_friction_nm * std::tanh(omega_wheel / p.coulomb_smoothing_radps) +
                  p.viscous_friction_nms * omega_wheel;
  return w;
}

// y = [x, y, theta, v, omega, phi_L, phi_R, motor work, friction loss, electrical energy].
Plant::Vec Plant::derivative(const Vec& y, double ul, double ur) const {
  const PlantParams& p = params_;
  const double theta = y(2), v = y(3), om = y(4);
  const double r = p.wheel_radius_m, R = p.half_track_m;
  const double wl = (v - R * om) / r, wr = (v + R * om) / r;
  const Wheel left = wheel(wl, ul, p.left_motor_scale);
  const Wheel right = wheel(wr, ur, p.right_motor_scale);
  const double tl = left.motor_nm - left.friction_nm;
  const double tr = right.motor_nm - right.friction_nm;
  const double md = p.mass_kg * p.com_offset_m;
  Vec d;
  d(0) = v * std::cos(theta);
  d(1) = v * std::sin(theta);
  d(2) = om;
  d(3) = ((tr + tl) / r + md * om * om) / m_eff_;
  d(4) = (R * (tr - tl) / r - md * v * om) / i_eff_;
  d(5) = wl;
  d(6) = wr;
  d(7) = left.motor_nm * wl + right.motor_nm * wr;
  d(8) = left.friction_nm * wl + right.friction_nm * wr;
  d(9) = ul * left.current_a + ur * right.current_a;
  return d;
}

void Plant::step(double dt, double left_v, double right_v) {
  if (!(dt > 0) || !std::isfinite(dt)) {
    throw std::invalid_argument(fmt::format("Plant::step: dt = {} s must be > 0", dt));
  }
  if (!std::isfinite(left_v) || !std::isfinite(right_v)) {
    throw std::invalid_argument(
        fmt::format("Plant::step: non-finite motor voltage ({}, {})", left_v, right_v));
  }
  // The driver: with no PWM, deadband or battery this is the clamp to +-V alone.
  bool clipped_left = false, clipped_right = false;
  const double ul = driver_.output_v(left_v, &clipped_left);
  const double ur = driver_.output_v(right_v, &clipped_right);
  saturated_ = clipped_left || clipped_right;
  applied_left_v_ = ul;
  applied_right_v_ = ur;
  if (model_) {
    model_->step(dt, ul, ur);
    model_->write_state(state_);
    time_s_ += dt;
    return;
  }

  Vec y;
  y << state_.x_m, state_.y_m, state_.theta_rad, state_.v_mps, state_.omega_radps,
      state_.wheel_left_rad, state_.wheel_right_rad, work_j_, friction_j_, electrical_j_;
  const Vec k1 = derivative(y, ul, ur);
  const Vec k2 = derivative(y + 0.5 * dt * k1, ul, ur);
  const Vec k3 = derivative(y + 0.5 * dt * k2, ul, ur);
  const Vec k4 = derivative(y + dt * k3, ul, ur);
  y += (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);

  state_.x_m = y(0);
  state_.y_m = y(1);
  state_.theta_rad = y(2);
  state_.v_mps = y(3);
  state_.omega_radps = y(4);
  state_.wheel_left_rad = y(5);
  state_.wheel_right_rad = y(6);
  work_j_ = y(7);
  friction_j_ = y(8);
  electrical_j_ = y(9);
  time_s_ += dt;
}

double Plant::wheel_rate_left_radps() const {
  if (model_) return model_->wheel_rate(0);
  return (state_.v_mps - params_.half_track_m * state_.omega_radps) / params_.wheel_radius_m;
}

double Plant::wheel_rate_right_radps() const {
  if (model_) return model_->wheel_rate(1);
  return (state_.v_mps + params_.half_track_m * state_.omega_radps) / params_.wheel_radius_m;
}

double Plant::motor_rate_left_radps() const {
  return model_ ? model_->motor_rate(0) : wheel_rate_left_radps();
}

double Plant::motor_rate_right_radps() const {
  return model_ ? model_->motor_rate(1) : wheel_rate_right_radps();
}

double Plant::encoder_angle_left_rad() const {
  return model_ ? model_->encoder_angle(0) : state_.wheel_left_rad;
}

double Plant::encoder_angle_right_rad() const {
  return model_ ? model_->encoder_angle(1) : state_.wheel_right_rad;
}

PlantContacts Plant::contacts() const {
  return model_ ? model_->contacts() : PlantContacts{};
}

double Plant::max_stable_step_s() const {
  // The rigid bound of the header comment, with the smaller wheel and the wheels' own inertia.
  const PlantParams& p = params_;
  const double r = std::min(p.wheel_radius_left_m(), p.wheel_radius_right_m());
  const double jw = 2.0 * p.wheel_inertia_kgm2;
  const double j = std::min((m_eff_ * r * r + jw) / 2.0,
                            (i_eff_ * r * r / (p.half_track_m * p.half_track_m) + jw) / 2.0);
  const double scale = std::max(p.left_motor_scale, p.right_motor_scale);
  const double kw = p.gear_ratio * p.gear_ratio * p.torque_constant_nm_a *
                    p.backemf_constant_vs_rad * scale * scale / p.motor_resistance_ohm;
  const double coulomb =
      p.stiction_torque_nm > 0 ? 0.0 : p.coulomb_friction_nm / p.coulomb_smoothing_radps;
  const double bound = 2.78 * j / (coulomb + p.viscous_friction_nms + kw);
  return model_ ? std::min(bound, model_->max_stable_step()) : bound;
}

double Plant::applied_left_v() const {
  return model_ && params_.battery_resistance_ohm > 0 ? model_->terminal_volts(0) : applied_left_v_;
}

double Plant::applied_right_v() const {
  return model_ && params_.battery_resistance_ohm > 0 ? model_->terminal_volts(1)
                                                      : applied_right_v_;
}

Eigen::Vector2d Plant::controlled_point(double L) const {
  return ground::controlled_point(state_.x_m, state_.y_m, state_.theta_rad, L);
}

namespace {
Eigen::Matrix<double, 10, 1> state_vector(const PlantState& s) {
  Eigen::Matrix<double, 10, 1> y = Eigen::Matrix<double, 10, 1>::Zero();
  y(0) = s.x_m;
  y(1) = s.y_m;
  y(2) = s.theta_rad;
  y(3) = s.v_mps;
  y(4) = s.omega_radps;
  y(5) = s.wheel_left_rad;
  y(6) = s.wheel_right_rad;
  return y;
}
}  // namespace

double Plant::accel_mps2() const {
  if (model_) return model_->accelerations()(0);
  return derivative(state_vector(state_), applied_left_v_, applied_right_v_)(3);
}

double Plant::yaw_accel_radps2() const {
  if (model_) return model_->accelerations()(2);
  return derivative(state_vector(state_), applied_left_v_, applied_right_v_)(4);
}

Eigen::Vector2d Plant::body_accel_mps2(double xs) const {
  if (model_) {
    // A point x_s ahead of A moves with (v, v_y + x_s omega) in the rotating body frame.
    const Eigen::Vector3d a = model_->accelerations();
    const double v = state_.v_mps, vy = state_.lateral_mps, om = state_.omega_radps;
    return {a(0) - om * vy - xs * om * om, a(1) + om * v + xs * a(2)};
  }
  const auto d = derivative(state_vector(state_), applied_left_v_, applied_right_v_);
  const double v = state_.v_mps, om = state_.omega_radps;
  return {d(3) - xs * om * om, v * om + xs * d(4)};
}

double Plant::motor_torque_left_nm() const {
  if (model_) return model_->motor_torque(0);
  return wheel(wheel_rate_left_radps(), applied_left_v_, params_.left_motor_scale).motor_nm;
}

double Plant::motor_torque_right_nm() const {
  if (model_) return model_->motor_torque(1);
  return wheel(wheel_rate_right_radps(), applied_right_v_, params_.right_motor_scale).motor_nm;
}

double Plant::kinetic_energy_j() const {
  if (model_) return model_->kinetic_energy();
  return 0.5 * m_eff_ * state_.v_mps * state_.v_mps +
         0.5 * i_eff_ * state_.omega_radps * state_.omega_radps;
}

double Plant::motor_work_j() const {
  return model_ ? model_->energy(0) : work_j_;
}
double Plant::friction_loss_j() const {
  return model_ ? model_->energy(1) : friction_j_;
}
double Plant::slip_loss_j() const {
  return model_ ? model_->energy(2) : 0.0;
}
double Plant::electrical_energy_j() const {
  return model_ ? model_->energy(3) : electrical_j_;
}
double Plant::battery_energy_j() const {
  return model_ ? model_->energy(4) : electrical_j_;
}
double Plant::battery_loss_j() const {
  return model_ ? model_->energy(5) : 0.0;
}
double Plant::impact_loss_j() const {
  return model_ ? model_->impact_loss() : 0.0;
}
double Plant::bus_voltage_v() const {
  return model_ ? model_->bus_voltage() : params_.supply_voltage_v;
}

}  // namespace ground
