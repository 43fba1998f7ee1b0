// The hybrid plant model's class (internal to ground::core): modes of held constraints, RK4
// inside a mode (plant_hybrid.cpp), events between modes (plant_hybrid_events.cpp). The model
// is described in include/ground/plant.hpp, "The hybrid model".
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <vector>

#include "plant_model.hpp"

namespace ground::detail {

namespace hybrid {
constexpr int kMaxEvents = 4;        // events located inside one step; later ones at its end
constexpr double kMinStep = 1e-9;    // [s] an event closer than this to the start is "now"
constexpr double kRk4Stable = 2.78;  // RK4 on the real axis: stable for dt |lambda| < 2.785
constexpr double kGravity = 9.81;    // [m/s^2]

constexpr unsigned bit(int j) {
  return 1u << j;
}

}  // namespace hybrid

class HybridPlant final : public PlantModel {
 public:
  static constexpr int kDof = 7;          // u = (v, v_y, omega, w_L, w_R, m_L, m_R)
  static constexpr int kConstraints = 7;  // gear L/R, stick L/R, ground L/R, lateral
  static constexpr int kSize = 14;        // q (7), u (7)
  using Vec = Eigen::Matrix<double, kDof, 1>;
  using Mat = Eigen::Matrix<double, kDof, kDof>;
  using RowMat = Eigen::Matrix<double, kDof, kDof, Eigen::RowMajor>;
  using Row = Eigen::Matrix<double, 1, kDof>;
  using Y = Eigen::Matrix<double, kSize, 1>;
  // Work, friction, slip, electrical, battery, battery loss [J]: integrated by the same RK4.
  using Energies = Eigen::Matrix<double, 6, 1>;

  // @throws ConfigError when a mode has a free degree of freedom without inertia (the table's
  // cross-field checks prevent it).
  HybridPlant(const PlantParams& p, const MotorDriver& driver, const PlantState& s);
  std::unique_ptr<PlantModel> clone() const override {
    return std::make_unique<HybridPlant>(*this);
  }

  void set_state(const PlantState& s) override;
  void step(double dt, double ul, double ur) override;
  void write_state(PlantState& s) const override;

  double wheel_rate(int side) const override { return y_(kU + 3 + side); }
  double motor_rate(int side) const override { return y_(kU + 5 + side); }
  double encoder_angle(int side) const override { return y_(3 + side) + y_(5 + side); }
  Eigen::Vector3d accelerations() const override;
  double motor_torque(int side) const override;
  double terminal_volts(int side) const override;
  double bus_voltage() const override;
  double kinetic_energy() const override;
  double energy(int k) const override { return energies_(k); }
  double impact_loss() const override { return impact_j_; }
  PlantContacts contacts() const override;
  // RK4 bound of the motor side alone (backlash) or of a slipping wheel with its motor.
  double max_stable_step() const override;

 private:
  static constexpr int kU = 7;  // first velocity in y
  enum Kind : std::uint8_t { kAbsent, kPermanent, kGear, kFriction };
  struct Constraint {
    Row g = Row::Zero();
    // g's nonzeros (at most 3): the per-step products use them.
    int n = 0;
    int idx[3] = {0, 0, 0};
    double val[3] = {0, 0, 0};
    double dot(const double* u) const {
      double r = 0;
      for (int i = 0; i < n; ++i) r += val[i] * u[idx[i]];
      return r;
    }
    Kind kind = kAbsent;
    double static_limit = 0, kinetic_limit = 0;
    bool slip_loss = false;  // its sliding dissipation counts as slip (else gear-train friction)
  };
  struct Mode {
    Mat p;          // udot = p f
    RowMat lambda;  // constraint forces lambda_j = lambda.row(j) f (rows of released ones are 0)
    // p = s w with s (first k columns) a basis of the free velocities and w = (S^T M S)^-1 S^T
    // (first k rows): for k <= 3 the product through them is the cheaper one.
    int k = 0;
    Mat s;
    RowMat w;
    void accelerations(const Vec& f, double* out) const;
  };
  struct Eval {
    Vec f;
    double tau_motor[2], volts[2], bus;
    Energies rates;
  };
  struct Event {
    int j = -1;
    double alpha = 1;
  };

  const Mode& mode(unsigned mask) const;
  Mode compute_mode(unsigned mask) const;
  void eval(const Y& y, Eval& e) const;
  Y derivative(const Y& y, const Mode& m, const Eval& e, double cos_th, double sin_th) const;
  // One RK4 step of h from y0 (e0: the evaluation at y0); adds the energies' increments to de.
  Y rk4(const Y& y0, double h, const Mode& m, const Eval& e0, Energies& de) const;
  void release(Eval& e0);
  Event first_event(const Y& y0, const Y& y1) const;
  bool crossed(int j, const Y& y) const;
  void engage(int forced, double dt);
  void snap_gaps();
  double ke(const Vec& u) const { return 0.5 * u.dot(mm_ * u); }
  Vec u() const { return y_.segment<kDof>(kU); }

  // Parameters.
  double mass_, md_, rl_, rr_, half_, half_gap_;
  double ra_, inv_ra_, inv_vs_, ku_[2], kb_[2];  // ku_, kb_: N K_T s_i, N K_b s_i
  double tau_c_, visc_, inv_ws_;
  bool stiction_, battery_;
  MotorDriver driver_;
  Mat mm_;  // M
  std::array<Constraint, kConstraints> c_;
  unsigned permanent_ = 0;  // bits of the constraints that always hold
  unsigned tyre_ = 0;       // bits of the tyre constraints that may slide (ground, lateral)

  // State.
  Y y_ = Y::Zero();
  Energies energies_ = Energies::Zero();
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
