// The hybrid plant model: modes of held constraints, RK4 inside a mode, events between modes
// (see include/ground/plant.hpp, "The hybrid model").
#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <vector>

#include "plant_model.hpp"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <numbers>

namespace ground::detail {

namespace {

constexpr int kMaxEvents = 4;        // events located inside one step; later ones at its end
constexpr double kMinStep = 1e-9;    // [s] an event closer than this to the start is "now"
constexpr double kRk4Stable = 2.78;  // RK4 on the real axis: stable for dt |lambda| < 2.785
constexpr double kGravity = 9.81;    // [m/s^2]

constexpr unsigned bit(int j) {
  return 1u << j;
}

}  // namespace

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

HybridPlant::HybridPlant(const PlantParams& p, const MotorDriver& driver, const PlantState& s)
    : driver_(driver) {
  slot_.fill(-1);
  mass_ = p.mass_kg;
  md_ = p.mass_kg * p.com_offset_m;
  rl_ = p.wheel_radius_left_m();
  rr_ = p.wheel_radius_right_m();
  half_ = p.half_track_m;
  half_gap_ = 0.5 * p.backlash_deg * std::numbers::pi / 180.0;
  ra_ = p.motor_resistance_ohm;
  inv_ra_ = 1.0 / ra_;
  inv_vs_ = 1.0 / driver.supply_voltage_v;
  const double scale[2] = {p.left_motor_scale, p.right_motor_scale};
  for (int i = 0; i < 2; ++i) {
    ku_[i] = p.gear_ratio * p.torque_constant_nm_a * scale[i];
    kb_[i] = p.gear_ratio * p.backemf_constant_vs_rad * scale[i];
  }
  tau_c_ = p.coulomb_friction_nm;
  visc_ = p.viscous_friction_nms;
  inv_ws_ = 1.0 / p.coulomb_smoothing_radps;
  stiction_ = p.stiction_torque_nm > 0;
  battery_ = p.battery_resistance_ohm > 0;

  const double jr = p.gear_ratio * p.gear_ratio * p.rotor_inertia_kgm2;
  mm_.setZero();
  mm_(0, 0) = p.mass_kg;
  mm_(1, 1) = p.mass_kg;
  mm_(1, 2) = mm_(2, 1) = md_;
  mm_(2, 2) = p.inertia_kgm2 + md_ * p.com_offset_m;
  mm_(3, 3) = mm_(4, 4) = p.wheel_inertia_kgm2;
  mm_(5, 5) = mm_(6, 6) = jr;

  const double load = p.wheel_load_n();
  for (int i = 0; i < 2; ++i) {
    Constraint& gear = c_[static_cast<std::size_t>(i)];
    gear.g(3 + i) = 1;
    gear.g(5 + i) = -1;
    gear.kind = p.backlash_deg > 0 ? kGear : kPermanent;

    Constraint& stick = c_[static_cast<std::size_t>(2 + i)];
    stick.g(5 + i) = 1;
    stick.kind = stiction_ ? kFriction : kAbsent;
    stick.static_limit = p.stiction_torque_nm;
    stick.kinetic_limit = p.coulomb_friction_nm;

    // r_i omega_w - (v -/+ R omega) = 0: the contact point does not slide.
    Constraint& ground = c_[static_cast<std::size_t>(4 + i)];
    ground.g(0) = -1;
    ground.g(2) = i == 0 ? half_ : -half_;
    ground.g(3 + i) = i == 0 ? rl_ : rr_;
    ground.kind = p.longitudinal_friction_coefficient ? kFriction : kPermanent;
    ground.static_limit = ground.kinetic_limit =
        p.longitudinal_friction_coefficient.value_or(0) * load;
    ground.slip_loss = true;
  }
  Constraint& lateral = c_[6];
  lateral.g(1) = 1;
  lateral.kind = p.lateral_friction_coefficient ? kFriction : kPermanent;
  lateral.static_limit = lateral.kinetic_limit =
      p.lateral_friction_coefficient.value_or(0) * 2.0 * load;
  lateral.slip_loss = true;
  for (Constraint& c : c_) {
    for (int i = 0; i < kDof; ++i) {
      if (c.g(i) != 0) {
        c.idx[c.n] = i;
        c.val[c.n] = c.g(i);
        ++c.n;
      }
    }
  }
  for (int j = 0; j < kConstraints; ++j) {
    if (c_[static_cast<std::size_t>(j)].kind == kPermanent) permanent_ |= bit(j);
    if (c_[static_cast<std::size_t>(j)].kind == kFriction && j >= 4) tyre_ |= bit(j);
  }
  set_state(s);
  // Every mode the step may reach must have inertia in each free direction. The mode holding
  // only the permanent constraints is the freest: every other one restricts its velocities to
  // a subspace, where S^T M S stays positive definite. Building it now fails a bad combination
  // at construction rather than in the middle of a run.
  mode(permanent_);
}

void HybridPlant::set_state(const PlantState& s) {
  y_.setZero();
  y_(0) = s.x_m;
  y_(1) = s.y_m;
  y_(2) = s.theta_rad;
  y_(3) = s.wheel_left_rad;
  y_(4) = s.wheel_right_rad;
  y_(5) = std::clamp(s.backlash_left_rad, -half_gap_, half_gap_);
  y_(6) = std::clamp(s.backlash_right_rad, -half_gap_, half_gap_);
  const double wl = (s.v_mps - half_ * s.omega_radps) / rl_;
  const double wr = (s.v_mps + half_ * s.omega_radps) / rr_;
  y_(kU + 0) = s.v_mps;
  y_(kU + 1) = s.lateral_mps;
  y_(kU + 2) = s.omega_radps;
  y_(kU + 3) = wl;
  y_(kU + 4) = wr;
  y_(kU + 5) = wl;
  y_(kU + 6) = wr;
  active_ = permanent_;
  sigma_.fill(0);
  side_.fill(0);
  for (int i = 0; i < 2; ++i) {
    if (c_[static_cast<std::size_t>(i)].kind == kGear && std::fabs(y_(5 + i)) >= half_gap_) {
      active_ |= bit(i);
      side_[static_cast<std::size_t>(i)] = y_(5 + i) > 0 ? 1 : -1;
    }
  }
  for (int j = 2; j < kConstraints; ++j) {
    const Constraint& c = c_[static_cast<std::size_t>(j)];
    if (c.kind != kFriction) continue;
    const double w = c.g.dot(u());
    if (w == 0) {
      active_ |= bit(j);
    } else {
      sigma_[static_cast<std::size_t>(j)] = w > 0 ? 1 : -1;
    }
  }
}

void HybridPlant::write_state(PlantState& s) const {
  s.x_m = y_(0);
  s.y_m = y_(1);
  s.theta_rad = y_(2);
  s.wheel_left_rad = y_(3);
  s.wheel_right_rad = y_(4);
  s.backlash_left_rad = y_(5);
  s.backlash_right_rad = y_(6);
  s.v_mps = y_(kU + 0);
  s.lateral_mps = y_(kU + 1);
  s.omega_radps = y_(kU + 2);
}

const HybridPlant::Mode& HybridPlant::mode(unsigned mask) const {
  std::int16_t& slot = slot_[mask];
  if (slot < 0) {
    modes_.push_back(compute_mode(mask));
    slot = static_cast<std::int16_t>(modes_.size() - 1);
  }
  return modes_[static_cast<std::size_t>(slot)];
}

HybridPlant::Mode HybridPlant::compute_mode(unsigned mask) const {
  const int na = std::popcount(mask);
  Eigen::MatrixXd g(na, kDof);
  for (int j = 0, r = 0; j < kConstraints; ++j) {
    if (mask & bit(j)) g.row(r++) = c_[static_cast<std::size_t>(j)].g;
  }
  // S: a basis of the velocities the held constraints allow (null space of G).
  Eigen::MatrixXd s = Eigen::MatrixXd::Identity(kDof, kDof);
  if (na > 0) {
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(g.transpose());
    const Eigen::MatrixXd q = qr.householderQ();
    s = q.rightCols(kDof - qr.rank());
  }
  Mode md;
  md.p.setZero();
  md.lambda.setZero();
  if (s.cols() > 0) {
    const Eigen::MatrixXd mz = s.transpose() * mm_ * s;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(mz, Eigen::EigenvaluesOnly);
    const double lo = eig.eigenvalues().minCoeff(), hi = eig.eigenvalues().maxCoeff();
    if (!(lo > 1e-12 * hi)) {
      throw ConfigError(fmt::format(
          "plant: a free part of the drivetrain has no inertia (constraints held: {:#09b}); "
          "give rotor_inertia_kgm2 and wheel_inertia_kgm2",
          mask));
    }
    const Eigen::MatrixXd w = mz.llt().solve(s.transpose());
    md.p = s * w;
    md.k = static_cast<int>(s.cols());
    md.s.setZero();
    md.w.setZero();
    md.s.leftCols(md.k) = s;
    md.w.topRows(md.k) = w;
  }
  if (na > 0) {
    // M udot = f + G^T lambda and udot = P f: lambda = (G G^T)^-1 G (M P - I) f.
    const Eigen::MatrixXd gg = g * g.transpose();
    const Eigen::MatrixXd rows =
        gg.completeOrthogonalDecomposition().solve(g * (mm_ * md.p - Mat::Identity()));
    for (int j = 0, r = 0; j < kConstraints; ++j) {
      if (mask & bit(j)) md.lambda.row(j) = rows.row(r++);
    }
  }
  return md;
}

void HybridPlant::eval(const Y& y, Eval& e) const {
  const double v = y(kU), vy = y(kU + 1), om = y(kU + 2);
  e.f(0) = md_ * om * om + mass_ * om * vy;
  e.f(1) = -mass_ * om * v;
  e.f(2) = -md_ * om * v;
  e.f(3) = 0;
  e.f(4) = 0;
  const double vs = driver_.supply_voltage_v;
  const double duty[2] = {ul_ * inv_vs_, ur_ * inv_vs_};
  const double wm[2] = {y(kU + 5), y(kU + 6)};
  const double emf[2] = {kb_[0] * wm[0], kb_[1] * wm[1]};
  e.bus = battery_ ? driver_.bus_voltage_v(duty[0], duty[1], emf[0], emf[1], ra_) : vs;
  double work = 0, friction = 0, slip = 0, electrical = 0, battery_current = 0;
  for (int i = 0; i < 2; ++i) {
    const double volts = battery_ ? duty[i] * e.bus : (i == 0 ? ul_ : ur_);
    const double current = (volts - emf[i]) * inv_ra_;
    const double motor = ku_[i] * current;
    // Stick-slip: while the motor side slides, tau_c against its motion (stick constraint
    // 2 + i released with direction sigma); while it sticks the constraint holds it.
    const double fr = stiction_
                          ? visc_ * wm[i] + ((active_ & bit(2 + i)) ? 0.0 : tau_c_ * sigma_[2 + i])
                          : tau_c_ * std::tanh(wm[i] * inv_ws_) + visc_ * wm[i];
    e.f(5 + i) = motor - fr;
    e.tau_motor[i] = motor;
    e.volts[i] = volts;
    work += motor * wm[i];
    friction += fr * wm[i];
    electrical += volts * current;
    battery_current += duty[i] * current;
  }
  // Sliding constraints: a constant force against the sliding velocity.
  for (unsigned sliding = tyre_ & ~active_; sliding; sliding &= sliding - 1) {
    const int j = std::countr_zero(sliding);
    const Constraint& c = c_[static_cast<std::size_t>(j)];
    const double sg = sigma_[static_cast<std::size_t>(j)];
    const double force = c.kinetic_limit * sg;
    for (int i = 0; i < c.n; ++i) e.f(c.idx[i]) -= force * c.val[i];
    const double loss = force * c.dot(y.data() + kU);
    (c.slip_loss ? slip : friction) += loss;
  }
  e.rates << work, friction, slip, electrical, vs * battery_current,
      driver_.battery_resistance_ohm * battery_current * battery_current;
}

namespace {
// out = S_K (W_K f) with the first K columns of S and rows of W (fixed sizes: unrolled).
template <int K, class S, class W, class F>
void through_basis(const S& s, const W& w, const F& f, double* out) {
  const Eigen::Matrix<double, K, 1> c = w.template topRows<K>() * f;
  Eigen::Map<Eigen::Matrix<double, 7, 1>>(out).noalias() = s.template leftCols<K>() * c;
}
}  // namespace

void HybridPlant::Mode::accelerations(const Vec& f, double* out) const {
  switch (k) {
    case 0:
      Eigen::Map<Vec>(out).setZero();
      return;
    case 1:
      return through_basis<1>(s, w, f, out);
    case 2:
      return through_basis<2>(s, w, f, out);
    case 3:
      return through_basis<3>(s, w, f, out);
    default:
      Eigen::Map<Vec>(out).noalias() = p * f;
  }
}

HybridPlant::Y HybridPlant::derivative(const Y& y, const Mode& md, const Eval& e, double c,
                                       double s) const {
  const double v = y(kU), vy = y(kU + 1), om = y(kU + 2);
  Y d;
  d(0) = v * c - vy * s;
  d(1) = v * s + vy * c;
  d(2) = om;
  d(3) = y(kU + 3);
  d(4) = y(kU + 4);
  d(5) = y(kU + 5) - y(kU + 3);
  d(6) = y(kU + 6) - y(kU + 4);
  md.accelerations(e.f, d.data() + kU);
  return d;
}

HybridPlant::Y HybridPlant::rk4(const Y& y0, double h, const Mode& md, const Eval& e0,
                                Energies& de) const {
  Eval e;
  Energies rates = e0.rates;
  const double c0 = std::cos(y0(2)), s0 = std::sin(y0(2));
  double c, s;
  const Y k1 = derivative(y0, md, e0, c0, s0);
  Y y = y0 + 0.5 * h * k1;
  eval(y, e);
  rotated(c0, s0, y0(2), y(2) - y0(2), c, s);
  const Y k2 = derivative(y, md, e, c, s);
  rates += 2.0 * e.rates;
  y = y0 + 0.5 * h * k2;
  eval(y, e);
  rotated(c0, s0, y0(2), y(2) - y0(2), c, s);
  const Y k3 = derivative(y, md, e, c, s);
  rates += 2.0 * e.rates;
  y = y0 + h * k3;
  eval(y, e);
  rotated(c0, s0, y0(2), y(2) - y0(2), c, s);
  const Y k4 = derivative(y, md, e, c, s);
  rates += e.rates;
  de += (h / 6.0) * rates;
  return y0 + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

void HybridPlant::release(Eval& e0) {
  for (int iter = 0; iter < kConstraints; ++iter) {
    const unsigned held = active_ & ~permanent_;
    if (!held) return;
    const Mode& md = mode(active_);
    int worst = -1;
    double score = 1, worst_lambda = 0;
    for (int j = 0; j < kConstraints; ++j) {
      if (!(held & bit(j))) continue;
      const Constraint& c = c_[static_cast<std::size_t>(j)];
      const double lambda = md.lambda.row(j).dot(e0.f);
      if (c.kind == kGear) {
        // The gears would have to pull: they part.
        if (side_[static_cast<std::size_t>(j)] * lambda < 0) {
          worst = j;
          break;
        }
      } else if (const double r = std::fabs(lambda) / c.static_limit; r > score) {
        score = r;
        worst = j;
        worst_lambda = lambda;
      }
    }
    if (worst < 0) return;
    active_ &= ~bit(worst);
    if (c_[static_cast<std::size_t>(worst)].kind == kFriction) {
      // Without the constraint force the velocity develops against it.
      sigma_[static_cast<std::size_t>(worst)] = worst_lambda > 0 ? -1 : 1;
    }
    eval(y_, e0);
  }
}

bool HybridPlant::crossed(int j, const Y& y) const {
  const Constraint& c = c_[static_cast<std::size_t>(j)];
  if (c.kind == kGear) return std::fabs(y(5 + j)) >= half_gap_;
  return sigma_[static_cast<std::size_t>(j)] * c.dot(y.data() + kU) <= 0;
}

HybridPlant::Event HybridPlant::first_event(const Y& y0, const Y& y1) const {
  Event best;
  const unsigned open = ~active_ & ~permanent_;
  for (int j = 0; j < kConstraints; ++j) {
    const Constraint& c = c_[static_cast<std::size_t>(j)];
    if (!(open & bit(j)) || c.kind == kAbsent || !crossed(j, y1)) continue;
    double a;
    if (c.kind == kGear) {
      const double d0 = y0(5 + j), d1 = y1(5 + j);
      const double target = d1 > 0 ? half_gap_ : -half_gap_;
      a = d1 != d0 ? (target - d0) / (d1 - d0) : 1.0;
    } else {
      const double sg = sigma_[static_cast<std::size_t>(j)];
      const double w0 = sg * c.dot(y0.data() + kU);
      const double w1 = sg * c.dot(y1.data() + kU);
      a = w0 > 0 ? w0 / (w0 - w1) : 0.0;
    }
    a = std::clamp(a, 0.0, 1.0);
    if (best.j < 0 || a < best.alpha) best = Event{j, a};
  }
  return best;
}

void HybridPlant::engage(int forced, double dt) {
  unsigned add = 0;
  const unsigned open = ~active_ & ~permanent_;
  for (int j = 0; j < kConstraints; ++j) {
    const Constraint& c = c_[static_cast<std::size_t>(j)];
    if (!(open & bit(j)) || c.kind == kAbsent) continue;
    if (j != forced && !crossed(j, y_)) continue;
    add |= bit(j);
    if (c.kind == kGear) {
      const double d = y_(5 + j);
      const double closing = y_(kU + 5 + j) - y_(kU + 3 + j);
      side_[static_cast<std::size_t>(j)] = d != 0 ? (d > 0 ? 1 : -1) : (closing >= 0 ? 1 : -1);
    }
  }
  if (!add) return;
  active_ |= add;
  // The inelastic impulse: u+ = P M u. A static friction that would have to deliver more
  // impulse than its limit over the step lets go (the impact drags it).
  const Vec u0 = u();
  const Vec mu = mm_ * u0;
  for (int iter = 0; iter < kConstraints; ++iter) {
    const Vec impulse = mode(active_).lambda * mu;
    int worst = -1;
    double score = 1;
    for (int j = 0; j < kConstraints; ++j) {
      const Constraint& c = c_[static_cast<std::size_t>(j)];
      if (c.kind != kFriction || !(active_ & bit(j))) continue;
      if (const double r = std::fabs(impulse(j)) / (c.static_limit * dt); r > score) {
        score = r;
        worst = j;
      }
    }
    if (worst < 0) break;
    active_ &= ~bit(worst);
    sigma_[static_cast<std::size_t>(worst)] = impulse(worst) > 0 ? -1 : 1;
  }
  const Vec u1 = mode(active_).p * mu;
  impact_j_ += ke(u0) - ke(u1);
  y_.segment<kDof>(kU) = u1;
  snap_gaps();
}

void HybridPlant::snap_gaps() {
  for (int i = 0; i < 2; ++i) {
    if (c_[static_cast<std::size_t>(i)].kind == kGear && (active_ & bit(i))) {
      y_(5 + i) = side_[static_cast<std::size_t>(i)] * half_gap_;
    }
  }
}

void HybridPlant::step(double dt, double ul, double ur) {
  ul_ = ul;
  ur_ = ur;
  double left = dt;
  int events = 0;
  Eval e0;
  while (left > 0) {
    eval(y_, e0);
    release(e0);
    const Mode& md = mode(active_);  // no mode() call below until the next iteration
    const Y y0 = y_;
    Energies de = Energies::Zero();
    const Y y1 = rk4(y0, left, md, e0, de);
    const Event ev = first_event(y0, y1);
    if (ev.j < 0 || events == kMaxEvents) {
      y_ = y1;
      energies_ += de;
      if (ev.j >= 0) engage(-1, dt);
      break;
    }
    ++events;
    const double h = ev.alpha * left;
    if (h >= left) {
      y_ = y1;
      energies_ += de;
      left = 0;
    } else if (h > kMinStep) {
      Energies part = Energies::Zero();
      y_ = rk4(y0, h, md, e0, part);
      energies_ += part;
      left -= h;
    }
    engage(ev.j, dt);
  }
  snap_gaps();
}

Eigen::Vector3d HybridPlant::accelerations() const {
  Eval e;
  eval(y_, e);
  const Vec a = mode(active_).p * e.f;
  return {a(0), a(1), a(2)};
}

double HybridPlant::motor_torque(int side) const {
  Eval e;
  eval(y_, e);
  return e.tau_motor[side];
}

double HybridPlant::terminal_volts(int side) const {
  Eval e;
  eval(y_, e);
  return e.volts[side];
}

double HybridPlant::bus_voltage() const {
  Eval e;
  eval(y_, e);
  return e.bus;
}

double HybridPlant::kinetic_energy() const {
  return ke(u());
}

PlantContacts HybridPlant::contacts() const {
  PlantContacts k;
  for (int i = 0; i < 2; ++i) {
    k.gear_engaged[i] = (active_ & bit(i)) != 0;
    k.motor_stuck[i] =
        c_[static_cast<std::size_t>(2 + i)].kind == kFriction && (active_ & bit(2 + i));
    k.wheel_slipping[i] =
        c_[static_cast<std::size_t>(4 + i)].kind == kFriction && !(active_ & bit(4 + i));
  }
  k.sliding_sideways = c_[6].kind == kFriction && !(active_ & bit(6));
  return k;
}

double HybridPlant::max_stable_step() const {
  const double kw = std::max(ku_[0] * kb_[0], ku_[1] * kb_[1]) / ra_;
  const double slope = (stiction_ ? 0.0 : tau_c_ * inv_ws_) + visc_ + kw;
  double bound = std::numeric_limits<double>::infinity();
  if (c_[0].kind == kGear) bound = std::min(bound, kRk4Stable * mm_(5, 5) / slope);
  if (c_[4].kind == kFriction)
    bound = std::min(bound, kRk4Stable * (mm_(5, 5) + mm_(3, 3)) / slope);
  return bound;
}

std::unique_ptr<PlantModel> make_hybrid_plant(const PlantParams& p, const MotorDriver& driver,
                                              const PlantState& s) {
  return std::make_unique<HybridPlant>(p, driver, s);
}

}  // namespace ground::detail
