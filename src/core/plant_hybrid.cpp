// The hybrid plant model: modes of held constraints, RK4 inside a mode, events between modes
// (see include/ground/plant.hpp, "The hybrid model").
#include "plant_hybrid.hpp"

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

using namespace hybrid;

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

}  // namespace ground::detail
