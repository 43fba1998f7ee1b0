// Plant effects beyond the rigid model (plant.hpp, "Effects"): unequal wheels and the true track,
// backlash, stiction, the driver (PWM, deadband, battery sag) and tyre slip, each against a hand
// calculation or an independent integration; the hybrid model against the rigid one where
// they must agree; the effects' fields and cross-field rules.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>
#include <numbers>
#include <random>
#include <vector>

#include "ground/plant.hpp"
#include "plant_params.hpp"

namespace ground {
namespace {

using test::test_params;
using ::testing::HasSubstr;

constexpr double kPi = std::numbers::pi;
constexpr double kG = 9.81;

// Random piecewise-constant voltages (fixed seed, 0.25 s holds, saturating some of the time),
// applied to every plant given, the same on each.
void drive_random(std::vector<Plant*> plants, double seconds, unsigned seed,
                  const std::function<void()>& each_step = {}) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> volts(-14, 14);
  double ul = 0, ur = 0;
  const int steps = static_cast<int>(std::lround(seconds / 1e-3));
  for (int i = 0; i < steps; ++i) {
    if (i % 250 == 0) {
      ul = volts(rng);
      ur = volts(rng);
    }
    for (Plant* p : plants) p->step(1e-3, ul, ur);
    if (each_step) each_step();
  }
}

TEST(PlantEffects, EachEffectSelectsTheModelItNeeds) {
  // Effects on the input alone, a caster without slip and neutral values keep the rigid model
  // (and with it the exact arithmetic of the runs recorded before the effects existed).
  PlantParams p = test_params();
  p.left_wheel_radius_scale = 1;
  p.pwm_bits = 10;
  p.driver_deadband_v = 0.5;
  p.caster_offset_m = 0.08;
  EXPECT_EQ(Plant(p).model_kind(), PlantModelKind::kRigid);
  EXPECT_EQ(Plant(test_params()).model_kind(), PlantModelKind::kRigid);
  using K = PlantModelKind;
  const std::vector<std::pair<std::function<void(PlantParams&)>, K>> each = {
      {[](PlantParams& q) { q.left_wheel_radius_scale = 0.99; }, K::kReduced},
      {[](PlantParams& q) { q.right_wheel_radius_scale = 1.01; }, K::kReduced},
      {[](PlantParams& q) { q.wheel_inertia_kgm2 = 1e-5; }, K::kReduced},
      {[](PlantParams& q) { q.battery_resistance_ohm = 0.5; }, K::kReduced},
      {[](PlantParams& q) { q.backlash_deg = 1; }, K::kHybrid},
      {[](PlantParams& q) { q.stiction_torque_nm = 0.02; }, K::kHybrid},
      {[](PlantParams& q) { q.longitudinal_friction_coefficient = 0.8; }, K::kHybrid},
      {[](PlantParams& q) { q.lateral_friction_coefficient = 0.8; }, K::kHybrid},
  };
  for (std::size_t i = 0; i < each.size(); ++i) {
    PlantParams q = test_params();
    each[i].first(q);
    EXPECT_EQ(Plant(q).model_kind(), each[i].second) << "effect " << i;
  }
}

TEST(PlantEffects, HybridModelIsTheRigidOneWhileTheTyresGrip) {
  // mu = 10 on 7.36 N of load per wheel: 74 N of grip against at most 0.72 N m / 0.035 m = 21 N
  // of traction and a few N of side force, so no limit is reached and every constraint holds:
  // the hybrid model is then the reduced one (plant.hpp) and differs only by rounding.
  PlantParams p = test_params();
  p.com_offset_m = 0.02;
  p.left_motor_scale = 0.95;
  PlantParams h = p;
  h.longitudinal_friction_coefficient = 10;
  h.lateral_friction_coefficient = 10;
  Plant rigid(p), hybrid(h);
  ASSERT_EQ(hybrid.model_kind(), PlantModelKind::kHybrid);
  double worst = 0;
  drive_random({&rigid, &hybrid}, 8.0, 11, [&] {
    const PlantState &a = rigid.state(), &b = hybrid.state();
    worst = std::max({worst, std::fabs(a.x_m - b.x_m), std::fabs(a.y_m - b.y_m),
                      std::fabs(a.theta_rad - b.theta_rad), std::fabs(a.v_mps - b.v_mps),
                      std::fabs(a.wheel_left_rad - b.wheel_left_rad)});
    const PlantContacts c = hybrid.contacts();
    ASSERT_FALSE(c.wheel_slipping[0] || c.wheel_slipping[1] || c.sliding_sideways);
  });
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(std::fabs(rigid.state().x_m) + std::fabs(rigid.state().y_m), 0.1);
  EXPECT_NEAR(hybrid.state().lateral_mps, 0.0, 1e-12);  // rounding only
  EXPECT_NEAR(hybrid.motor_work_j(), rigid.motor_work_j(), 1e-9 * std::fabs(rigid.motor_work_j()));
  EXPECT_NEAR(hybrid.friction_loss_j(), rigid.friction_loss_j(), 1e-9 * rigid.friction_loss_j());
  EXPECT_NEAR(hybrid.kinetic_energy_j(), rigid.kinetic_energy_j(), 1e-9);
  EXPECT_EQ(hybrid.slip_loss_j(), 0.0);
  EXPECT_EQ(hybrid.impact_loss_j(), 0.0);
}

TEST(PlantEffects, ReducedAndHybridModelsAgreeWhileTheTyresGrip) {
  // Unequal wheels, a wheel inertia and battery sag: the reduced model (Mbar, Bbar of plant.hpp)
  // and the hybrid model with grip that is never exceeded integrate the same dynamics.
  PlantParams p = test_params();
  p.com_offset_m = 0.02;
  p.left_wheel_radius_scale = 0.97;
  p.right_wheel_radius_scale = 1.01;
  p.wheel_inertia_kgm2 = 2e-5;
  p.battery_resistance_ohm = 0.5;
  PlantParams h = p;
  h.longitudinal_friction_coefficient = 10;
  h.lateral_friction_coefficient = 10;
  Plant reduced(p), hybrid(h);
  ASSERT_EQ(reduced.model_kind(), PlantModelKind::kReduced);
  double worst = 0;
  drive_random({&reduced, &hybrid}, 8.0, 12, [&] {
    const PlantState &a = reduced.state(), &b = hybrid.state();
    worst = std::max({worst, std::fabs(a.x_m - b.x_m), std::fabs(a.y_m - b.y_m),
                      std::fabs(a.theta_rad - b.theta_rad), std::fabs(a.v_mps - b.v_mps),
                      std::fabs(a.wheel_right_rad - b.wheel_right_rad)});
  });
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(std::fabs(reduced.state().theta_rad), 0.5);
  EXPECT_NEAR(reduced.kinetic_energy_j(), hybrid.kinetic_energy_j(), 1e-9);
  EXPECT_NEAR(reduced.battery_loss_j(), hybrid.battery_loss_j(), 1e-9 * hybrid.battery_loss_j());
  EXPECT_NEAR(reduced.accel_mps2(), hybrid.accel_mps2(), 1e-7);
  EXPECT_NEAR(reduced.body_accel_mps2(0.05).y(), hybrid.body_accel_mps2(0.05).y(), 1e-7);
  const double residual =
      reduced.kinetic_energy_j() - (reduced.motor_work_j() - reduced.friction_loss_j());
  EXPECT_LT(std::fabs(residual), 1e-7 * std::fabs(reduced.motor_work_j()));
  EXPECT_NEAR(reduced.battery_energy_j(), reduced.electrical_energy_j() + reduced.battery_loss_j(),
              1e-9 * reduced.battery_energy_j());
}

TEST(PlantEffects, UnequalWheelsFollowTheDerivedDynamics) {
  // plant.hpp, "Unequal wheels": Mbar nudot + Vbar nu = Bbar tau, evaluated here from the
  // formulas with r_L = 0.97 r, a wheel inertia of its own and a CoM offset.
  PlantParams p = test_params();
  p.com_offset_m = 0.01;
  p.left_wheel_radius_scale = 0.97;
  p.wheel_inertia_kgm2 = 1e-5;
  PlantState s;
  s.v_mps = 0.3;
  s.omega_radps = 0.5;
  Plant plant(p, s);
  plant.step(1e-9, 4, 5);  // holds the voltages; the state moves by ~nothing

  const double m = 1.5, d = 0.01, ic = 0.01, R = 0.1, rr = 0.035, rl = 0.97 * 0.035;
  const double j = 900 * 5e-7 + 1e-5;  // N^2 J_m + J_w
  const double v = 0.3, om = 0.5;
  const double wr = (v + R * om) / rr, wl = (v - R * om) / rl;
  auto tau = [](double u, double w) {
    return 0.06 * u - 0.018 * w - 0.01 * std::tanh(w / 0.05) - 0.001 * w;
  };
  Eigen::Matrix2d mbar;
  mbar << m + j * (1 / (rr * rr) + 1 / (rl * rl)), j * R * (1 / (rr * rr) - 1 / (rl * rl)),
      j * R * (1 / (rr * rr) - 1 / (rl * rl)),
      ic + m * d * d + j * R * R * (1 / (rr * rr) + 1 / (rl * rl));
  Eigen::Matrix2d bbar;
  bbar << 1 / rr, 1 / rl, R / rr, -R / rl;
  Eigen::Matrix2d vbar;
  vbar << 0, -m * d * om, m * d * om, 0;
  const Eigen::Vector2d nudot = mbar.inverse() * (bbar * Eigen::Vector2d(tau(5, wr), tau(4, wl)) -
                                                  vbar * Eigen::Vector2d(v, om));
  EXPECT_NEAR(plant.accel_mps2(), nudot(0), 1e-7);
  EXPECT_NEAR(plant.yaw_accel_radps2(), nudot(1), 1e-7);
  EXPECT_NEAR(plant.wheel_rate_left_radps(), wl, 1e-7);
  EXPECT_NEAR(plant.wheel_rate_right_radps(), wr, 1e-7);
}

// A straight-voltage run; returns the steady arc's radius measured from the geometry: the
// pose at 5 s gives the centre c = A + rho_expected (-sin theta, cos theta), and the distance
// from c at 10 s is returned.
struct Arc {
  double v, omega, wl, wr, radius_at_10s;
};
Arc run_arc(const PlantParams& p, double rho_expected) {
  Plant plant(p);
  for (int i = 0; i < 5000; ++i) plant.step(1e-3, 6.0, 6.0);
  const PlantState a = plant.state();
  const Eigen::Vector2d c(a.x_m - rho_expected * std::sin(a.theta_rad),
                          a.y_m + rho_expected * std::cos(a.theta_rad));
  Arc out{a.v_mps, a.omega_radps, plant.wheel_rate_left_radps(), plant.wheel_rate_right_radps(), 0};
  for (int i = 0; i < 5000; ++i) plant.step(1e-3, 6.0, 6.0);
  out.radius_at_10s = std::hypot(plant.state().x_m - c.x(), plant.state().y_m - c.y());
  return out;
}

TEST(PlantEffects, LeftWheelThreePercentSmallDrivesTheExpectedArc) {
  // Equal volts and motors, d = 0: at steady state Bbar tau = Vbar nu = 0, so each wheel torque
  // is zero and both wheels turn at the straight-line rate w = (0.06 * 6 - 0.01) / 0.019 =
  // 18.421053 rad/s. With r_R = 0.035, r_L = 0.03395 m, R = 0.1 m:
  //   v = (r_R + r_L) w / 2 = 0.635066 m/s, omega = (r_R - r_L) w / (2 R) = 0.0967105 rad/s
  //   (left: towards the small wheel), rho = R (r_R + r_L) / (r_R - r_L) = 6.566667 m.
  PlantParams p = test_params();
  p.left_wheel_radius_scale = 0.97;
  const Arc a = run_arc(p, 6.566667);
  PlantParams ph = p;  // the hybrid model, tyres gripping: the same arc
  ph.longitudinal_friction_coefficient = 10;
  EXPECT_NEAR(run_arc(ph, 6.566667).radius_at_10s, 6.566667, 1e-5);
  EXPECT_NEAR(a.wl, 18.421053, 1e-6);
  EXPECT_NEAR(a.wr, 18.421053, 1e-6);
  EXPECT_NEAR(a.v, 0.635066, 1e-6);
  EXPECT_NEAR(a.omega, 0.0967105, 1e-7);
  EXPECT_NEAR(a.radius_at_10s, 6.566667, 1e-5);
  // The true track differs from the model's: R = 0.11 m gives rho = 7.223333 m.
  p.half_track_m = 0.11;
  const Arc b = run_arc(p, 7.223333);
  EXPECT_NEAR(b.omega, 0.00105 * 18.421053 / 0.22, 1e-7);
  EXPECT_NEAR(b.radius_at_10s, 7.223333, 1e-5);
}

// The motor side alone inside the play (independent of the plant code): J_r wdot = k_u U -
// (k_w + b) w - tau_c tanh(w / w_s), the gap delta moving at w - w_wheel with the wheel at
// w_wheel. Returns the time [s] the gap takes from delta0 to delta1 (RK4, 1 us).
double free_play_time(double u, double w0, double w_wheel, double delta0, double delta1) {
  auto wdot = [u](double w) {
    return (0.06 * u - 0.019 * w - 0.01 * std::tanh(w / 0.05)) / 4.5e-4;
  };
  const double h = 1e-6;
  double w = w0, delta = delta0, t = 0;
  const double dir = delta1 > delta0 ? 1 : -1;
  while (dir * (delta1 - delta) > 0) {
    const double k1 = wdot(w), k2 = wdot(w + 0.5 * h * k1), k3 = wdot(w + 0.5 * h * k2),
                 k4 = wdot(w + h * k3);
    const double d_next = delta + h *
                                      ((w - w_wheel) + (w + 0.5 * h * k1 - w_wheel) * 2 +
                                       (w + 0.5 * h * k2 - w_wheel) * 2 + (w + h * k3 - w_wheel)) /
                                      6;
    if (dir * (delta1 - d_next) <= 0) return t + h * (delta1 - delta) / (d_next - delta);
    delta = d_next;
    w += h * (k1 + 2 * k2 + 2 * k3 + k4) / 6;
    t += h;
  }
  return t;
}

TEST(PlantEffects, BacklashShowsItsDeadBandInTheWheelAndTheEncoder) {
  // 2 degrees of play: b = 0.0349066 rad, b/2 = 0.0174533 rad. The plant starts in the middle.
  PlantParams p = test_params();
  p.backlash_deg = 2;
  const double half = kPi / 180;
  Plant plant(p);
  ASSERT_FALSE(plant.contacts().gear_engaged[0]);
  // +3 V from rest: each motor side crosses b/2 on its own; the robot does not move until the
  // gears touch. Independently: the motor side needs t1 to turn b/2.
  const double t1 = free_play_time(3, 0, 0, 0, half);
  int steps = 0;
  while (!plant.contacts().gear_engaged[0]) {
    ASSERT_EQ(plant.state().x_m, 0.0);
    ASSERT_EQ(plant.state().wheel_left_rad, 0.0);
    plant.step(1e-3, 3, 3);
    ASSERT_LT(++steps, 100);
  }
  EXPECT_EQ(steps, static_cast<int>(std::ceil(t1 / 1e-3))) << "t1 = " << t1;
  EXPECT_TRUE(plant.contacts().gear_engaged[1]);
  EXPECT_EQ(plant.state().backlash_left_rad, half);
  EXPECT_NEAR(plant.encoder_angle_left_rad() - plant.state().wheel_left_rad, half, 1e-15);
  EXPECT_GT(plant.impact_loss_j(), 0.0);  // the motor sides hit the resting wheels

  // Steady at +3 V: w0 = (0.06 * 3 - 0.01) / 0.019 = 8.947368 rad/s.
  for (int i = 0; i < 2000; ++i) plant.step(1e-3, 3, 3);
  EXPECT_NEAR(plant.wheel_rate_left_radps(), 8.947368, 1e-5);
  const double v0 = plant.state().v_mps, wheel0 = plant.state().wheel_left_rad;
  const double enc0 = plant.encoder_angle_left_rad();
  // Reverse to -3 V: the gears part at once, the motor sides cross the play backwards while
  // the robot coasts (no drive and no friction reach the wheels: v stays exactly constant) and
  // engage on the other flank after t2: the wheel's dead band. The encoder sees b less travel
  // than the wheel over the reversal: its dead band.
  const double t2 = free_play_time(-3, 8.947368, 8.947368, half, -half);
  steps = 0;
  do {
    plant.step(1e-3, -3, -3);
    ++steps;
    if (!plant.contacts().gear_engaged[0]) ASSERT_EQ(plant.state().v_mps, v0);
    ASSERT_LT(steps, 100);
  } while (!plant.contacts().gear_engaged[0]);
  EXPECT_EQ(steps, static_cast<int>(std::ceil(t2 / 1e-3))) << "t2 = " << t2;
  EXPECT_EQ(plant.state().backlash_left_rad, -half);
  const double wheel_travel = plant.state().wheel_left_rad - wheel0;
  const double encoder_travel = plant.encoder_angle_left_rad() - enc0;
  EXPECT_NEAR(wheel_travel - encoder_travel, 2 * half, 1e-12);
  EXPECT_GT(wheel_travel, 0.0);  // still rolling forward
  // Energy, the impacts included (KE(0) = 0).
  const double residual = plant.kinetic_energy_j() -
                          (plant.motor_work_j() - plant.friction_loss_j() - plant.impact_loss_j());
  EXPECT_LT(std::fabs(residual), 1e-7 * std::fabs(plant.motor_work_j()));
}

TEST(PlantEffects, StictionHoldsUntilTheBreakawayTorque) {
  // tau_s = 0.03 N m, tau_c = 0.01 N m. At rest the motor torque k_u U = 0.06 U is held until
  // it exceeds 0.03 N m: U > 0.5 V. A ramp of 1 V/s, sampled mid-step (0.4995, 0.5005 V, ...),
  // breaks away on the step held at 0.5005 V, the 501st.
  PlantParams p = test_params();
  p.stiction_torque_nm = 0.03;
  Plant plant(p);
  ASSERT_TRUE(plant.contacts().motor_stuck[0]);
  int i = 0;
  for (; i < 500; ++i) {
    const double u = (i + 0.5) * 1e-3;
    plant.step(1e-3, u, u);
    ASSERT_EQ(plant.state().x_m, 0.0) << "moved at U = " << u;
    ASSERT_EQ(plant.motor_rate_left_radps(), 0.0);
  }
  plant.step(1e-3, 0.5005, 0.5005);
  EXPECT_GT(plant.state().v_mps, 0.0);
  EXPECT_FALSE(plant.contacts().motor_stuck[0]);
  // Sliding, the friction is exactly tau_c + b w: at 6 V the terminal rate is the rigid model's
  // (0.36 - 0.01) / 0.019 = 18.421053 rad/s.
  for (int k = 0; k < 3000; ++k) plant.step(1e-3, 6, 6);
  EXPECT_NEAR(plant.wheel_rate_left_radps(), 18.421053, 1e-6);
  // Released, the robot brakes (back-emf and friction), sticks and then stays exactly at rest.
  for (int k = 0; k < 2000; ++k) plant.step(1e-3, 0, 0);
  EXPECT_TRUE(plant.contacts().motor_stuck[0]);
  EXPECT_TRUE(plant.contacts().motor_stuck[1]);
  EXPECT_EQ(plant.state().v_mps, 0.0);
  EXPECT_EQ(plant.state().omega_radps, 0.0);
  const double x = plant.state().x_m;
  for (int k = 0; k < 100; ++k) plant.step(1e-3, 0.4, 0.4);  // below breakaway
  EXPECT_EQ(plant.state().x_m, x);
  const double residual = plant.kinetic_energy_j() -
                          (plant.motor_work_j() - plant.friction_loss_j() - plant.impact_loss_j());
  EXPECT_LT(std::fabs(residual), 1e-7 * plant.motor_work_j());
}

TEST(PlantEffects, DriverDeadbandAndPwmResolution) {
  PlantParams p = test_params();
  p.driver_deadband_v = 1.0;
  Plant plant(p);
  plant.step(1e-3, 0.9, -0.9);
  EXPECT_EQ(plant.applied_left_v(), 0.0);
  EXPECT_EQ(plant.applied_right_v(), 0.0);
  EXPECT_EQ(plant.state().v_mps, 0.0);
  plant.step(1e-3, 1.1, -1.1);
  EXPECT_EQ(plant.applied_left_v(), 1.1);  // above the deadband: the command itself
  EXPECT_EQ(plant.applied_right_v(), -1.1);
  // 8-bit PWM on 12 V: steps of 12 / 255 V. 1 V -> round(21.25) = 21 steps = 0.988235 V;
  // 6 V -> round(127.5) = 128 steps = 6.023529 V, so the terminal rate is
  // (0.06 * 6.023529 - 0.01) / 0.019 = 18.495356 rad/s.
  PlantParams q = test_params();
  q.pwm_bits = 8;
  Plant pwm(q);
  pwm.step(1e-3, 1.0, -1.0);
  EXPECT_NEAR(pwm.applied_left_v(), 0.988235, 1e-6);
  EXPECT_NEAR(pwm.applied_right_v(), -0.988235, 1e-6);
  pwm.step(1e-3, 12.5, 12.0);
  EXPECT_TRUE(pwm.saturated());
  EXPECT_EQ(pwm.applied_left_v(), 12.0);
  for (int i = 0; i < 3000; ++i) pwm.step(1e-3, 6, 6);
  EXPECT_NEAR(pwm.wheel_rate_left_radps(), 18.495356, 1e-5);
}

TEST(PlantEffects, BatteryResistanceSagsTheSupplyUnderLoad) {
  // R_b = 1 ohm, R_a = 5 ohm. Stalled at full command (duties 1, no back-emf):
  // V_bus = 12 / (1 + 1 * 2 / 5) = 8.571429 V at each motor.
  PlantParams p = test_params();
  p.battery_resistance_ohm = 1.0;
  Plant plant(p);
  plant.step(1e-9, 12, 12);
  EXPECT_NEAR(plant.bus_voltage_v(), 8.571429, 1e-5);
  EXPECT_NEAR(plant.applied_left_v(), 8.571429, 1e-5);
  // Steady at a 6 V command (duty 0.5), wheel rate w, e = N K_b w = 0.3 w:
  //   V_bus = (12 + 1 * 2 * 0.5 * 0.3 w / 5) / (1 + 1 * 2 * 0.25 / 5) = (12 + 0.06 w) / 1.1,
  //   u = V_bus / 2, and 0.06 u - 0.018 w = 0.01 + 0.001 w, so 0.06 (6 + 0.03 w) = 1.1 (0.01 +
  //   0.019 w): w = 0.349 / 0.0191 = 18.272251 rad/s (18.421053 with a stiff supply),
  //   V_bus = 11.905759 V.
  for (int i = 0; i < 3000; ++i) plant.step(1e-3, 6, 6);
  EXPECT_NEAR(plant.wheel_rate_left_radps(), 18.272251, 1e-5);
  EXPECT_NEAR(plant.bus_voltage_v(), 11.905759, 1e-5);
  // Where the energy goes: battery = terminals + its own resistance, at every instant.
  EXPECT_GT(plant.battery_loss_j(), 0.0);
  EXPECT_NEAR(plant.battery_energy_j(), plant.electrical_energy_j() + plant.battery_loss_j(),
              1e-9 * plant.battery_energy_j());
  const double residual =
      plant.kinetic_energy_j() - (plant.motor_work_j() - plant.friction_loss_j());
  EXPECT_LT(std::fabs(residual), 1e-7 * plant.motor_work_j());
}

TEST(PlantEffects, WheelsSlipBeyondTheirGrip) {
  // mu_x = 0.1, d = 0, no caster: N_i = m g / 2 = 7.3575 N, grip 0.73575 N per wheel, far below
  // what 12 V from rest asks for (0.72 N m / 0.035 m = 20.6 N). While both wheels slip the body
  // feels only the grip: vdot = 2 mu N_i / m = mu g = 0.981 m/s^2, while the wheels spin up.
  PlantParams p = test_params();
  p.longitudinal_friction_coefficient = 0.1;
  Plant plant(p);
  plant.step(1e-3, 12, 12);
  ASSERT_TRUE(plant.contacts().wheel_slipping[0]);
  ASSERT_TRUE(plant.contacts().wheel_slipping[1]);
  int slipping = 0;
  for (int i = 0; i < 3000; ++i) {
    plant.step(1e-3, 12, 12);
    if (plant.contacts().wheel_slipping[0]) {
      ++slipping;
      ASSERT_NEAR(plant.accel_mps2(), 0.981, 1e-9);
      ASSERT_GT(0.035 * plant.wheel_rate_left_radps(), plant.state().v_mps);
    }
  }
  // The wheels spin near 36 rad/s (1.26 m/s at the rim) within ~0.1 s and the body catches up
  // at 0.981 m/s^2: grip again after about 1.3 s, then the rigid terminal rate 37.368421 rad/s.
  EXPECT_GT(slipping, 1100);
  EXPECT_LT(slipping, 1500);
  EXPECT_FALSE(plant.contacts().wheel_slipping[0]);
  EXPECT_NEAR(plant.wheel_rate_left_radps(), 37.368421, 1e-4);
  // The encoders (wheel spin) counted more than the robot travelled.
  EXPECT_GT(0.035 * plant.encoder_angle_left_rad(), plant.state().x_m + 0.1);
  EXPECT_GT(plant.slip_loss_j(), 0.0);
  const double residual =
      plant.kinetic_energy_j() - (plant.motor_work_j() - plant.friction_loss_j() -
                                  plant.slip_loss_j() - plant.impact_loss_j());
  EXPECT_LT(std::fabs(residual), 1e-7 * plant.motor_work_j());

  // The caster carries part of the weight: c = 0.08 m, d = 0.02 m leave the wheels
  // (c - d) / c = 75 %: vdot = mu g 0.75 = 0.73575 m/s^2.
  p.com_offset_m = 0.02;
  p.caster_offset_m = 0.08;
  EXPECT_NEAR(p.wheel_load_n(), 1.5 * kG * 0.75 / 2, 1e-12);
  Plant cast(p);
  for (int i = 0; i < 100; ++i) cast.step(1e-3, 12, 12);
  ASSERT_TRUE(cast.contacts().wheel_slipping[0]);
  EXPECT_NEAR(cast.accel_mps2(), 0.73575, 1e-9);
}

TEST(PlantEffects, TheAxleSlidesSidewaysOnFastTurns) {
  // 2 V left, 12 V right turn at v ~ 0.76 m/s, omega ~ 5.5 rad/s: v omega ~ 4.2 m/s^2 of
  // centripetal acceleration. mu_y = 0.2 holds 0.2 g = 1.962 m/s^2 (d = 0: the side force acts
  // at A, F_y = m (v_ydot + omega v)); mu_y = 1 holds 9.81 and never slides. (No longitudinal
  // limit here: the wheels grip along their rims whatever the side force, a box of limits.)
  PlantParams p = test_params();
  p.lateral_friction_coefficient = 0.2;
  PlantParams grip = test_params();
  grip.lateral_friction_coefficient = 1.0;
  Plant slide(p), hold(grip), rigid(test_params());
  int sliding = 0;
  double max_lateral = 0;
  for (int i = 0; i < 4000; ++i) {
    for (Plant* q : {&slide, &hold, &rigid}) q->step(1e-3, 2, 12);
    if (slide.contacts().sliding_sideways) {
      ++sliding;
      ASSERT_NEAR(std::fabs(slide.body_accel_mps2(0).y()), 0.2 * kG, 1e-9);
    }
    max_lateral = std::max(max_lateral, std::fabs(slide.state().lateral_mps));
    ASSERT_FALSE(hold.contacts().sliding_sideways);
    ASSERT_NEAR(hold.state().x_m, rigid.state().x_m, 1e-9);
  }
  EXPECT_GT(sliding, 1000);
  EXPECT_GT(max_lateral, 0.01);
  // The grip caps the centripetal acceleration: at the steady slide the side force balance is
  // omega v = mu_y g (rigid: 4.2 m/s^2), and A moves at a large slip angle to its heading.
  const PlantState &s = slide.state(), &r = rigid.state();
  EXPECT_NEAR(s.omega_radps * s.v_mps, 0.2 * kG, 0.02);  // nearly steady after 4 s
  EXPECT_GT(r.omega_radps * r.v_mps, 4.0);
  EXPECT_GT(std::fabs(std::atan2(s.lateral_mps, s.v_mps)), 0.5);
  EXPECT_GT(slide.slip_loss_j(), 0.0);
  const double residual =
      slide.kinetic_energy_j() - (slide.motor_work_j() - slide.friction_loss_j() -
                                  slide.slip_loss_j() - slide.impact_loss_j());
  EXPECT_LT(std::fabs(residual), 1e-7 * slide.motor_work_j());
}

TEST(PlantEffects, StableStepBound) {
  // Rigid: J = min(m_eff r^2 / 2, I_eff r^2 / (2 R^2)) = min(1.3688e-3, 1.0625e-3) kg m^2,
  // slope tau_c / w_s + b + k_w = 0.2 + 0.001 + 0.018 = 0.219: dt < 2.78 J / 0.219 = 13.5 ms.
  EXPECT_NEAR(Plant(test_params()).max_stable_step_s(), 2.78 * 1.0625e-3 / 0.219, 1e-5);
  // The motor side alone in the play with a stiff tanh: J_r = 4.5e-4, slope 0.1 / 0.05 + 0.019:
  // 2.78 * 4.5e-4 / 2.019 = 0.62 ms, below the emulator's 1 ms. Stick-slip has no tanh slope.
  PlantParams p = test_params();
  p.backlash_deg = 1;
  p.coulomb_friction_nm = 0.1;
  EXPECT_NEAR(Plant(p).max_stable_step_s(), 2.78 * 4.5e-4 / 2.019, 1e-6);
  p.stiction_torque_nm = 0.1;
  EXPECT_GT(Plant(p).max_stable_step_s(), 0.05);
}

TEST(PlantEffects, FieldsAndCrossFieldRules) {
  auto message = [](const PlantParams& p) {
    try {
      p.validate();
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("valid");
  };
  PlantParams p = test_params();
  p.stiction_torque_nm = 0.005;
  EXPECT_EQ(message(p),
            "plant: stiction_torque_nm = 0.005 N m is below coulomb_friction_nm = 0.01 N m (the "
            "breakaway torque is at least the sliding one)");
  p = test_params();
  p.rotor_inertia_kgm2 = 0;
  p.backlash_deg = 1;
  EXPECT_THAT(message(p), HasSubstr("plant: backlash_deg = 1 deg needs rotor_inertia_kgm2 > 0"));
  p.backlash_deg = 0;
  p.longitudinal_friction_coefficient = 0.8;
  EXPECT_THAT(message(p), HasSubstr("longitudinal_friction_coefficient = 0.8 needs "
                                    "rotor_inertia_kgm2 or wheel_inertia_kgm2 > 0"));
  p = test_params();
  p.backlash_deg = 1;
  p.longitudinal_friction_coefficient = 0.8;
  EXPECT_THAT(message(p), HasSubstr("with backlash_deg needs wheel_inertia_kgm2 > 0"));
  p.wheel_inertia_kgm2 = 2e-5;
  EXPECT_EQ(message(p), "valid");
  p = test_params();
  p.com_offset_m = 0.02;
  p.caster_offset_m = -0.08;
  EXPECT_EQ(message(p),
            "plant: caster_offset_m = -0.08 m does not put the centre of mass (com_offset_m = "
            "0.02 m) between the axle and the caster");
  p.caster_offset_m = 0.015;
  EXPECT_THAT(message(p), HasSubstr("caster_offset_m = 0.015 m does not put"));
  p = test_params();
  p.driver_deadband_v = 12;
  EXPECT_THAT(message(p), HasSubstr("driver_deadband_v = 12 V is not below supply_voltage_v"));
  p = test_params();
  p.pwm_bits = 0;
  EXPECT_THAT(message(p), HasSubstr("pwm_bits = 0 is out of range [1, 24] bits"));

  // Scenario deviations: ranges from the same declarations, absent effects left out of the
  // JSON written back (run-log headers of scenarios without them stay as they were).
  EXPECT_THAT(
      [] {
        PlantDeviations::table().read(jsonconf::parse(R"({"backlash_deg": 40})", "d"),
                                      jsonconf::Source{"scenario"});
      },
      ::testing::ThrowsMessage<ConfigError>(
          "scenario: backlash_deg = 40 is out of range [0, 30] deg (gearbox play between each "
          "motor and its wheel (total))"));
  const jsonconf::json none = PlantDeviations::table().to_json(PlantDeviations{});
  EXPECT_EQ(none.size(), 13u) << none.dump();
  EXPECT_FALSE(none.contains("backlash_deg"));
  const PlantDeviations dev = PlantDeviations::table().read(
      jsonconf::parse(R"({"left_wheel_radius_scale": 0.97, "wheel_radius_scale": 1.01,
                          "backlash_deg": 1.5, "pwm_bits": 10, "caster_offset_m": 0.08})",
                      "d"),
      jsonconf::Source{"scenario"});
  RobotConfig robot;
  robot.mass_kg = 1.5;
  robot.inertia_kgm2 = 0.01;
  robot.wheel_radius_m = 0.035;
  robot.half_track_m = 0.1;
  robot.motor = {5, 0.01, 0.01, 30, 5e-7, 12};
  const PlantParams applied = dev.apply(robot);
  EXPECT_NEAR(applied.wheel_radius_left_m(), 0.035 * 1.01 * 0.97, 1e-15);
  EXPECT_NEAR(applied.wheel_radius_right_m(), 0.035 * 1.01, 1e-15);
  EXPECT_EQ(applied.backlash_deg, 1.5);
  EXPECT_EQ(applied.pwm_bits, 10);
  EXPECT_EQ(applied.caster_offset_m, 0.08);
  EXPECT_FALSE(applied.longitudinal_friction_coefficient.has_value());
  EXPECT_EQ(PlantDeviations::table().to_json(dev).size(), 17u);  // 13 + the 4 effects given
}

}  // namespace
}  // namespace ground
