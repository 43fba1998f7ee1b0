// Plant: energy balance, the rolling constraints, a straight line and a spin in place worked
// by hand, the CoM-offset coupling, saturation, parameters and deviations.
#include "ground/plant.hpp"
#include "plant_params.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace ground {
namespace {

using test::test_params;

using ::testing::HasSubstr;

// Motor constants: k_u = N K_T / R_a = 30 * 0.01 / 5 = 0.06 N m/V,
// k_w = N^2 K_T K_b / R_a = 900 * 1e-4 / 5 = 0.018 N m s/rad.
// At steady state tau_motor = tau_friction at each wheel:
//   k_u U - k_w w = tau_c tanh(w / w_s) + b w, and tanh(w / 0.05) = 1 for w ~ 18 rad/s, so
//   w = (k_u U - tau_c) / (k_w + b).

TEST(Plant, StraightLineTerminalSpeedWorkedByHand) {
  PlantParams p = test_params();
  p.com_offset_m = 0.01;  // d does not matter when omega = 0
  Plant plant(p);
  for (int i = 0; i < 3000; ++i) plant.step(1e-3, 6.0, 6.0);
  // w = (0.06 * 6 - 0.01) / (0.018 + 0.001) = 0.35 / 0.019 = 18.421053 rad/s,
  // v = r w = 0.035 * 18.421053 = 0.644737 m/s (time constant m_eff r^2 / 2 / 0.019 = 72 ms,
  // so after 3 s it is e^-41 away).
  EXPECT_NEAR(plant.wheel_rate_left_radps(), 18.421053, 1e-6);
  EXPECT_NEAR(plant.wheel_rate_right_radps(), 18.421053, 1e-6);
  EXPECT_NEAR(plant.state().v_mps, 0.644737, 1e-6);
  EXPECT_NEAR(plant.state().omega_radps, 0.0, 1e-15);
  EXPECT_NEAR(plant.state().theta_rad, 0.0, 1e-15);
  EXPECT_NEAR(plant.state().y_m, 0.0, 1e-15);
  EXPECT_NEAR(plant.accel_mps2(), 0.0, 1e-9);
  EXPECT_FALSE(plant.saturated());
}

TEST(Plant, SpinInPlaceWorkedByHand) {
  Plant plant(test_params());  // d = 0
  for (int i = 0; i < 3000; ++i) plant.step(1e-3, -6.0, 6.0);
  // Each wheel reaches the same 18.421053 rad/s (in opposite directions):
  // omega = r w / R = 0.035 * 18.421053 / 0.1 = 6.447368 rad/s, v = 0, A does not move.
  EXPECT_NEAR(plant.wheel_rate_right_radps(), 18.421053, 1e-6);
  EXPECT_NEAR(plant.wheel_rate_left_radps(), -18.421053, 1e-6);
  EXPECT_NEAR(plant.state().omega_radps, 6.447368, 1e-6);
  EXPECT_NEAR(plant.state().v_mps, 0.0, 1e-12);
  EXPECT_NEAR(plant.state().x_m, 0.0, 1e-12);
  EXPECT_NEAR(plant.state().y_m, 0.0, 1e-12);
  // Centripetal acceleration of a point 5 cm ahead of A: -x_s omega^2 forward.
  EXPECT_NEAR(plant.body_accel_mps2(0.05).x(), -0.05 * 6.447368 * 6.447368, 1e-5);
}

TEST(Plant, ComOffsetPushesTheAxleForwardWhenSpinning) {
  // Spinning with equal and opposite wheel torques: m_eff vdot = m d omega^2, so
  // vdot = 1.5 * 0.01 * 5^2 / m_eff, m_eff = 1.5 + 2 * 900 * 5e-7 / 0.035^2 = 2.234694 kg:
  // vdot = 0.375 / 2.234694 = 0.167808 m/s^2.
  PlantParams p = test_params();
  p.com_offset_m = 0.01;
  p.coulomb_friction_nm = 0;
  p.viscous_friction_nms = 0;
  PlantState s;
  s.omega_radps = 5;
  Plant plant(p, s);
  plant.step(1e-9, -3, 3);  // sets the held voltages; the state moves by ~nothing
  EXPECT_NEAR(plant.accel_mps2(), 0.375 / 2.234694, 1e-6);
  // And the yaw coupling: at v = 0.5, I_eff omegadot = R (tau_R - tau_L)/r - m d v omega.
  PlantState s2;
  s2.v_mps = 0.5;
  s2.omega_radps = 2;
  Plant p2(p, s2);
  p2.step(1e-9, 0, 0);
  const double wl = (0.5 - 0.1 * 2) / 0.035, wr = (0.5 + 0.1 * 2) / 0.035;
  const double tl = -0.018 * wl, tr = -0.018 * wr;  // back-emf braking at 0 V
  const double i_eff = 0.01 + 1.5 * 1e-4 + 2 * 900 * 5e-7 * 0.01 / (0.035 * 0.035);
  EXPECT_NEAR(p2.yaw_accel_radps2(), (0.1 * (tr - tl) / 0.035 - 0.015 * 0.5 * 2) / i_eff, 1e-6);
}

TEST(Plant, VoltageSaturates) {
  Plant plant(test_params());
  for (int i = 0; i < 3000; ++i) plant.step(1e-3, 20.0, 20.0);
  EXPECT_TRUE(plant.saturated());
  EXPECT_EQ(plant.applied_left_v(), 12.0);
  // w = (0.06 * 12 - 0.01) / 0.019 = 37.368421 rad/s
  EXPECT_NEAR(plant.wheel_rate_left_radps(), 37.368421, 1e-5);
}

// Runs random piecewise-constant voltages (fixed seed) with a CoM offset, friction and unequal
// motors; returns (KE change) - (motor work - friction loss).
double energy_residual(double dt, Plant* out = nullptr) {
  PlantParams p = test_params();
  p.com_offset_m = 0.02;
  p.left_motor_scale = 0.95;
  Plant plant(p);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> volts(-14, 14);  // saturates some of the time
  const double ke0 = plant.kinetic_energy_j();
  double ul = 0, ur = 0;
  const int steps = static_cast<int>(std::lround(8.0 / dt));
  const int hold = static_cast<int>(std::lround(0.25 / dt));
  for (int i = 0; i < steps; ++i) {
    if (i % hold == 0) {
      ul = volts(rng);
      ur = volts(rng);
    }
    plant.step(dt, ul, ur);
  }
  if (out) *out = plant;
  return (plant.kinetic_energy_j() - ke0) - (plant.motor_work_j() - plant.friction_loss_j());
}

TEST(Plant, EnergyBalanceOverARun) {
  Plant plant(test_params());
  const double r1 = energy_residual(1e-3, &plant);
  // dKE/dt = sum(tau omega_wheel) exactly, so the residual is only RK4's truncation error:
  // small against the energies moved (1.5e-7 J of 21 J here), and shrinking fast with the
  // step (measured: x9.4 for half the step; not the asymptotic 16 because the tanh friction
  // crosses zero within a single 1 ms step; accept > 6).
  const double scale = std::fabs(plant.motor_work_j()) + plant.friction_loss_j();
  EXPECT_GT(plant.friction_loss_j(), 0.1);
  EXPECT_LT(std::fabs(r1), 1e-7 * scale);
  const double r2 = energy_residual(5e-4);
  EXPECT_GT(std::fabs(r1) / std::fabs(r2), 6.0) << r1 << " " << r2;
  // The electrical energy covers the mechanical work plus copper losses (K_T = K_b).
  EXPECT_GT(plant.electrical_energy_j(), plant.motor_work_j());
}

// The same random run with every effect on: unequal wheels, a wheel inertia, backlash,
// stick-slip friction, tyre grip in both directions with a caster, the driver's PWM, deadband
// and battery. Each new loss joins the balance:
//   KE(t) - KE(0) = motor_work - friction_loss - slip_loss - impact_loss,
//   battery_energy = electrical_energy + battery_loss.
struct EffectsRun {
  double residual, scale, battery_residual;
  Plant plant;
};
EffectsRun energy_residual_all_effects(double dt) {
  PlantParams p = test_params();
  p.com_offset_m = 0.02;
  p.left_motor_scale = 0.95;
  p.left_wheel_radius_scale = 0.97;
  p.right_wheel_radius_scale = 1.01;
  p.half_track_m = 0.105;
  p.wheel_inertia_kgm2 = 2e-5;
  p.backlash_deg = 1.5;
  p.stiction_torque_nm = 0.02;
  p.longitudinal_friction_coefficient = 0.5;
  p.lateral_friction_coefficient = 0.4;
  p.caster_offset_m = 0.08;
  p.driver_deadband_v = 0.3;
  p.pwm_bits = 10;
  p.battery_resistance_ohm = 0.5;
  Plant plant(p);
  EXPECT_EQ(plant.model_kind(), PlantModelKind::kHybrid);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> volts(-14, 14);
  double ul = 0, ur = 0;
  const int steps = static_cast<int>(std::lround(8.0 / dt));
  const int hold = static_cast<int>(std::lround(0.25 / dt));
  for (int i = 0; i < steps; ++i) {
    if (i % hold == 0) {
      ul = volts(rng);
      ur = volts(rng);
    }
    plant.step(dt, ul, ur);
  }
  const double residual =
      plant.kinetic_energy_j() - (plant.motor_work_j() - plant.friction_loss_j() -
                                  plant.slip_loss_j() - plant.impact_loss_j());
  const double scale = std::fabs(plant.motor_work_j()) + plant.friction_loss_j() +
                       plant.slip_loss_j() + plant.impact_loss_j();
  const double battery =
      plant.battery_energy_j() - plant.electrical_energy_j() - plant.battery_loss_j();
  return {residual, scale, battery, plant};
}

TEST(Plant, EnergyBalanceWithEveryEffectOn) {
  const EffectsRun r = energy_residual_all_effects(1e-3);
  const Plant& plant = r.plant;
  // Every store and loss took part.
  EXPECT_GT(plant.friction_loss_j(), 0.01);
  EXPECT_GT(plant.slip_loss_j(), 0.01);
  EXPECT_GT(plant.impact_loss_j(), 1e-4);
  EXPECT_GT(plant.battery_loss_j(), 0.01);
  // The constraint forces do no work and the impacts are counted exactly, so the residual is
  // RK4's truncation error again: small against the energies moved.
  // (measured: 5.1e-7 J of 50 J, and x15 smaller for half the step: RK4's fourth order holds
  // across the mode changes because each event is located inside its step).
  EXPECT_LT(std::fabs(r.residual), 1e-7 * r.scale) << r.residual << " of " << r.scale;
  EXPECT_LT(std::fabs(r.battery_residual), 1e-9 * plant.battery_energy_j());
  const EffectsRun half = energy_residual_all_effects(5e-4);
  EXPECT_GT(std::fabs(r.residual) / std::fabs(half.residual), 6.0)
      << r.residual << " " << half.residual;
}

TEST(Plant, RollingConstraintsHold) {
  PlantParams p = test_params();
  p.com_offset_m = 0.015;
  Plant plant(p);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> volts(-10, 10);
  double ul = 0, ur = 0, lateral = 0, bound = 0, distance = 0, travelled = 0;
  for (int i = 0; i < 6000; ++i) {
    if (i % 300 == 0) {
      ul = volts(rng);
      ur = volts(rng);
    }
    const PlantState a = plant.state();
    plant.step(1e-3, ul, ur);
    const PlantState b = plant.state();
    // No slip: A moves along its heading. Over a step the chord's direction is the mean of
    // theta over the step, which differs from (theta_a + theta_b) / 2 by
    // (omega_b - omega_a) dt / 12 when omega changes linearly: lateral <= ds |d omega| dt / 12
    // (allow 2x). A slipping model (e.g. A moving with the centre of mass, lateral speed
    // d omega ~ 0.05 m/s here) would break it by orders of magnitude.
    const double th = 0.5 * (a.theta_rad + b.theta_rad);
    const double dx = b.x_m - a.x_m, dy = b.y_m - a.y_m;
    const double ds = std::hypot(dx, dy);
    lateral += std::fabs(-std::sin(th) * dx + std::cos(th) * dy);
    bound += 2.0 * ds * std::fabs(b.omega_radps - a.omega_radps) * 1e-3 / 12 + 1e-15;
    distance += ds;
    travelled += 0.5 * (a.v_mps + b.v_mps) * 1e-3;
  }
  EXPECT_GT(distance, 1.0);
  EXPECT_LT(lateral, bound);
  EXPECT_LT(bound, 1e-4 * distance);
  // Heading and path length follow the wheels exactly (linear invariants RK4 preserves):
  // theta = r (phi_R - phi_L) / (2R), s = r (phi_R + phi_L) / 2.
  const PlantState& s = plant.state();
  EXPECT_NEAR(s.theta_rad, 0.035 * (s.wheel_right_rad - s.wheel_left_rad) / 0.2, 1e-12);
  EXPECT_NEAR(travelled, 0.035 * (s.wheel_right_rad + s.wheel_left_rad) / 2, 1e-6);
}

TEST(Plant, ControlledPointIsAheadOfTheAxle) {
  PlantState s;
  s.x_m = 1;
  s.y_m = 2;
  s.theta_rad = M_PI / 2;
  Plant plant(test_params(), s);
  EXPECT_NEAR(plant.controlled_point(0.08).x(), 1.0, 1e-12);
  EXPECT_NEAR(plant.controlled_point(0.08).y(), 2.08, 1e-12);
}

TEST(Plant, BadInputsThrow) {
  Plant plant(test_params());
  EXPECT_THROW(plant.step(0, 1, 1), std::invalid_argument);
  EXPECT_THROW(plant.step(1e-3, NAN, 1), std::invalid_argument);
  PlantParams p = test_params();
  p.wheel_radius_m = 0;
  EXPECT_THAT([&] { Plant bad(p); },
              ::testing::ThrowsMessage<ConfigError>(
                  "plant: wheel_radius_m = 0 is out of range (0, 1] m (wheel radius r)"));
}

TEST(Plant, FromRobotPlusDeviations) {
  const RobotConfig robot =
      RobotConfig::load(std::string(GROUND_SOURCE_DIR) + "/config/robot.json");
  const PlantParams exact = PlantParams::from_robot(robot);
  EXPECT_EQ(exact.mass_kg, robot.mass_kg);
  EXPECT_EQ(exact.coulomb_friction_nm, 0);
  EXPECT_NEAR(exact.effective_mass_kg(), robot.effective_mass_kg(), 1e-15);
  EXPECT_NEAR(exact.effective_inertia_kgm2(), robot.effective_inertia_kgm2(), 1e-15);
  const PlantDeviations dev = PlantDeviations::table().read(
      jsonconf::parse(R"({"mass_scale": 1.2, "wheel_radius_scale": 1.01,
                          "coulomb_friction_nm": 0.008, "left_motor_scale": 0.97})",
                      "dev"),
      jsonconf::Source{"scenario"});
  const PlantParams p = dev.apply(robot);
  EXPECT_NEAR(p.mass_kg, 1.8, 1e-12);
  EXPECT_NEAR(p.wheel_radius_m, 0.03535, 1e-12);
  EXPECT_EQ(p.coulomb_friction_nm, 0.008);
  EXPECT_EQ(p.left_motor_scale, 0.97);
  EXPECT_EQ(p.inertia_kgm2, robot.inertia_kgm2);
  EXPECT_THAT(
      [] {
        PlantDeviations::table().read(jsonconf::parse(R"({"mass_scal": 1.2})", "d"),
                                      jsonconf::Source{"scenario"});
      },
      ::testing::ThrowsMessage<ConfigError>(
          "scenario: unknown field mass_scal; did you mean mass_scale?"));
  // PlantParams read from JSON: friction, scales and smoothing take their defaults.
  jsonconf::json j = PlantParams::table().to_json(exact);
  j.erase("coulomb_friction_nm");
  j.erase("coulomb_smoothing_radps");
  const PlantParams back = PlantParams::table().read(j, jsonconf::Source{"plant.json"});
  EXPECT_EQ(back.coulomb_friction_nm, 0.0);
  EXPECT_EQ(back.coulomb_smoothing_radps, 0.05);
  EXPECT_EQ(back.gear_ratio, 30);
  // The defaults are the members' initializers (declared once): an empty object reads back as
  // a default-constructed struct.
  const auto& dt = PlantDeviations::table();
  EXPECT_EQ(dt.to_json(dt.read(jsonconf::json::object(), jsonconf::Source{"d"})),
            dt.to_json(PlantDeviations{}));
}

}  // namespace
}  // namespace ground
