// The hybrid plant model behind ground::Plant when an effect needs it: extra degrees of freedom
// (lateral speed, each wheel's spin, each motor side) and constraints that hold or let go
// (gears, static friction, tyre grip). The model, its modes and its step are described in
// include/ground/plant.hpp ("The hybrid model"). Internal to ground_core.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <vector>

#include "ground/plant.hpp"

namespace ground::detail {

class HybridPlant {
 public:
  static constexpr int kDof = 7;          // u = (v, v_y, omega, w_L, w_R, m_L, m_R)
  static constexpr int kConstraints = 7;  // gear L/R, stick L/R, ground L/R, lateral
  static constexpr int kSize = 20;        // q (7), u (7), energies (6)
  using Vec = Eigen::Matrix<double, kDof, 1>;
  using Mat = Eigen::Matrix<double, kDof, kDof>;
  using Row = Eigen::Matrix<double, 1, kDof>;
  using Y = Eigen::Matrix<double, kSize, 1>;

  // @throws ConfigError when a mode has a free degree of freedom without inertia (the table's
  // cross-field checks prevent it).
  HybridPlant(const PlantParams& p, const MotorDriver& driver, const PlantState& s);

  void set_state(const PlantState& s);
  // Advances by dt with the driver outputs ul, ur [V] (at the nominal supply) held.
  void step(double dt, double ul, double ur);
  void write_state(PlantState& s) const;

  double wheel_rate(int side) const { return y_(kU + 3 + side); }
  double motor_rate(int side) const { return y_(kU + 5 + side); }
  double encoder_angle(int side) const { return y_(3 + side) + y_(5 + side); }
  // udot at the current state with the held inputs.
  Vec accelerations() const;
  double motor_torque(int side) const;
  double terminal_volts(int side) const;
  double bus_voltage() const;
  double kinetic_energy() const;
  double energy(int k) const {
    return y_(kE + k);
  }  // work, friction, slip, electrical, battery, battery loss
  double impact_loss() const { return impact_j_; }
  PlantContacts contacts() const;
  // RK4 bound of the motor side alone (backlash) or of a slipping wheel with its motor.
  double max_stable_step() const;

 private:
  static constexpr int kU = 7;   // first velocity in y
  static constexpr int kE = 14;  // first energy in y
  enum Kind : std::uint8_t { kAbsent, kPermanent, kGear, kFriction };
  struct Constraint {
    Row g = Row::Zero();
    Kind kind = kAbsent;
    double static_limit = 0, kinetic_limit = 0;
    bool slip_loss = false;  // its sliding dissipation counts as slip (else gear-train friction)
  };
  struct Mode {
    Mat p;       // udot = p f
    Mat lambda;  // constraint forces lambda_j = lambda.row(j) f (rows of released ones are 0)
  };
  struct Eval {
    Vec f;
    double tau_motor[2], volts[2], bus;
    double rates[6];
  };
  struct Event {
    int j = -1;
    double alpha = 1;
  };

  const Mode& mode(unsigned mask) const;
  Mode compute_mode(unsigned mask) const;
  void eval(const Y& y, Eval& e) const;
  Y derivative(const Y& y, const Mode& m, const Eval& e) const;
  Y rk4(const Y& y0, double h, const Mode& m, const Eval& e0) const;
  void release(Eval& e0);
  Event first_event(const Y& y0, const Y& y1) const;
  bool crossed(int j, const Y& y) const;
  void engage(int forced, double dt);
  void snap_gaps();
  double ke(const Vec& u) const { return 0.5 * u.dot(mm_ * u); }
  Vec u() const { return y_.segment<kDof>(kU); }

  // Parameters.
  double mass_, md_, rl_, rr_, half_, half_gap_;
  double ra_, ku_[2], kb_[2];  // N K_T s_i, N K_b s_i
  double tau_c_, visc_, ws_;
  bool stiction_, battery_;
  MotorDriver driver_;
  Mat mm_;  // M
  std::array<Constraint, kConstraints> c_;
  unsigned permanent_ = 0;

  // State.
  Y y_ = Y::Zero();
  unsigned active_ = 0;                    // bit j: constraint j holds
  std::array<int, kConstraints> sigma_{};  // released friction: direction of the sliding velocity
  std::array<int, 2> side_{};              // engaged gears: delta = side b/2
  double ul_ = 0, ur_ = 0;                 // held driver outputs
  double impact_j_ = 0;
  // Mode cache: modes_[slot_[mask]], slot -1 until computed. mode() may grow modes_: hold no
  // reference to a Mode across a call to it.
  mutable std::array<std::int16_t, 1u << kConstraints> slot_;
  mutable std::vector<Mode> modes_;
};

}  // namespace ground::detail
