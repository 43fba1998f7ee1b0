// The reduced model with unequal wheels (plant.hpp, "Unequal wheels: the reduced dynamics
// again"): the rigid model's no-slip dynamics Mbar nudot + Vbar nu = Bbar tau with the per-wheel
// torque map and reflected inertias, a wheel inertia of their own and the battery's sag, at the
// cost of the rigid model.
#include <Eigen/Dense>

#include <cmath>
#include <limits>

#include "plant_model.hpp"

namespace ground::detail {

namespace {

class ReducedPlant final : public PlantModel {
 public:
  // y = [x, y, theta, v, omega, phi_L, phi_R, work, friction, electrical, battery, battery loss].
  using Y = Eigen::Matrix<double, 12, 1>;

  ReducedPlant(const PlantParams& p, const MotorDriver& driver, const PlantState& s)
      : driver_(driver) {
    const double rl = p.wheel_radius_left_m(), rr = p.wheel_radius_right_m();
    inv_rl_ = 1.0 / rl;
    inv_rr_ = 1.0 / rr;
    half_ = p.half_track_m;
    md_ = p.mass_kg * p.com_offset_m;
    const double j = p.gear_ratio * p.gear_ratio * p.rotor_inertia_kgm2 + p.wheel_inertia_kgm2;
    const double sum = 1 / (rr * rr) + 1 / (rl * rl), diff = 1 / (rr * rr) - 1 / (rl * rl);
    mbar_ << p.mass_kg + j * sum, j * half_ * diff, j * half_ * diff,
        p.inertia_kgm2 + md_ * p.com_offset_m + j * half_ * half_ * sum;
    minv_ = mbar_.inverse();
    const double scale[2] = {p.left_motor_scale, p.right_motor_scale};
    for (int i = 0; i < 2; ++i) {
      ku_[i] = p.gear_ratio * p.torque_constant_nm_a * scale[i];
      kb_[i] = p.gear_ratio * p.backemf_constant_vs_rad * scale[i];
    }
    ra_ = p.motor_resistance_ohm;
    inv_ra_ = 1.0 / ra_;
    inv_vs_ = 1.0 / driver.supply_voltage_v;
    tau_c_ = p.coulomb_friction_nm;
    visc_ = p.viscous_friction_nms;
    inv_ws_ = 1.0 / p.coulomb_smoothing_radps;
    battery_ = p.battery_resistance_ohm > 0;
    set_state(s);
  }

  std::unique_ptr<PlantModel> clone() const override {
    return std::make_unique<ReducedPlant>(*this);
  }

  void set_state(const PlantState& s) override {
    y_.head<7>() << s.x_m, s.y_m, s.theta_rad, s.v_mps, s.omega_radps, s.wheel_left_rad,
        s.wheel_right_rad;
  }

  void step(double h, double ul, double ur) override {
    ul_ = ul;
    ur_ = ur;
    const Y y0 = y_;
    const double c0 = std::cos(y0(2)), s0 = std::sin(y0(2));
    double c, s;
    const Y k1 = derivative(y0, c0, s0);
    Y y = y0 + 0.5 * h * k1;
    rotated(c0, s0, y0(2), y(2) - y0(2), c, s);
    const Y k2 = derivative(y, c, s);
    y = y0 + 0.5 * h * k2;
    rotated(c0, s0, y0(2), y(2) - y0(2), c, s);
    const Y k3 = derivative(y, c, s);
    y = y0 + h * k3;
    rotated(c0, s0, y0(2), y(2) - y0(2), c, s);
    const Y k4 = derivative(y, c, s);
    y_ = y0 + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }

  void write_state(PlantState& s) const override {
    s.x_m = y_(0);
    s.y_m = y_(1);
    s.theta_rad = y_(2);
    s.v_mps = y_(3);
    s.omega_radps = y_(4);
    s.wheel_left_rad = y_(5);
    s.wheel_right_rad = y_(6);
    s.lateral_mps = 0;
    s.backlash_left_rad = s.backlash_right_rad = 0;
  }

  double wheel_rate(int side) const override {
    return side == 0 ? (y_(3) - half_ * y_(4)) * inv_rl_ : (y_(3) + half_ * y_(4)) * inv_rr_;
  }
  double motor_rate(int side) const override { return wheel_rate(side); }
  double encoder_angle(int side) const override { return y_(5 + side); }
  Eigen::Vector3d accelerations() const override {
    Drive d;
    const Y k = derivative(y_, std::cos(y_(2)), std::sin(y_(2)), &d);
    return {k(3), 0.0, k(4)};
  }
  double motor_torque(int side) const override { return drive().motor[side]; }
  double terminal_volts(int side) const override { return drive().volts[side]; }
  double bus_voltage() const override { return drive().bus; }
  double kinetic_energy() const override {
    const Eigen::Vector2d nu(y_(3), y_(4));
    return 0.5 * nu.dot(mbar_ * nu);
  }
  double energy(int k) const override {
    static constexpr int kIndex[6] = {7, 8, -1, 9, 10, 11};
    return kIndex[k] < 0 ? 0.0 : y_(kIndex[k]);
  }
  double impact_loss() const override { return 0; }
  PlantContacts contacts() const override { return {}; }
  double max_stable_step() const override { return std::numeric_limits<double>::infinity(); }

 private:
  struct Drive {
    double motor[2], volts[2], bus;
  };

  Drive drive() const {
    Drive d;
    derivative(y_, std::cos(y_(2)), std::sin(y_(2)), &d);
    return d;
  }

  Y derivative(const Y& y, double c, double s, Drive* out = nullptr) const {
    const double v = y(3), om = y(4);
    const double w[2] = {(v - half_ * om) * inv_rl_, (v + half_ * om) * inv_rr_};
    const double vs = driver_.supply_voltage_v;
    const double duty[2] = {ul_ * inv_vs_, ur_ * inv_vs_};
    const double emf[2] = {kb_[0] * w[0], kb_[1] * w[1]};
    const double bus = battery_ ? driver_.bus_voltage_v(duty[0], duty[1], emf[0], emf[1], ra_) : vs;
    double tau[2], work = 0, friction = 0, electrical = 0, battery_current = 0;
    for (int i = 0; i < 2; ++i) {
      const double volts = battery_ ? duty[i] * bus : (i == 0 ? ul_ : ur_);
      const double current = (volts - emf[i]) * inv_ra_;
      const double motor = ku_[i] * current;
      const double fr = tau_c_ * std::tanh(w[i] * inv_ws_) + visc_ * w[i];
      tau[i] = motor - fr;
      work += motor * w[i];
      friction += fr * w[i];
      electrical += volts * current;
      battery_current += duty[i] * current;
      if (out) {
        out->motor[i] = motor;
        out->volts[i] = volts;
      }
    }
    if (out) out->bus = bus;
    // Bbar tau - Vbar nu, then nudot = Mbar^-1 (...).
    const double fl = tau[0] * inv_rl_, fr = tau[1] * inv_rr_;
    const double rhs0 = fr + fl + md_ * om * om;
    const double rhs1 = half_ * (fr - fl) - md_ * v * om;
    Y d;
    d(0) = v * c;
    d(1) = v * s;
    d(2) = om;
    d(3) = minv_(0, 0) * rhs0 + minv_(0, 1) * rhs1;
    d(4) = minv_(1, 0) * rhs0 + minv_(1, 1) * rhs1;
    d(5) = w[0];
    d(6) = w[1];
    d(7) = work;
    d(8) = friction;
    d(9) = electrical;
    d(10) = vs * battery_current;
    d(11) = driver_.battery_resistance_ohm * battery_current * battery_current;
    return d;
  }

  MotorDriver driver_;
  double inv_rl_, inv_rr_, half_, md_;
  Eigen::Matrix2d mbar_, minv_;
  double ku_[2], kb_[2], ra_, inv_ra_, inv_vs_, tau_c_, visc_, inv_ws_;
  bool battery_;
  Y y_ = Y::Zero();
  double ul_ = 0, ur_ = 0;
};

}  // namespace

std::unique_ptr<PlantModel> make_reduced_plant(const PlantParams& p, const MotorDriver& driver,
                                               const PlantState& s) {
  return std::make_unique<ReducedPlant>(p, driver, s);
}

}  // namespace ground::detail
