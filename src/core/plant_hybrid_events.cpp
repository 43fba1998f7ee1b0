// The hybrid plant model: events between modes (constraints released over their limits, gaps
// that close, sliding that stops), the step that handles them, and what the model reports.
#include <algorithm>
#include <cmath>
#include <limits>

#include "plant_hybrid.hpp"

namespace ground::detail {

using namespace hybrid;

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
