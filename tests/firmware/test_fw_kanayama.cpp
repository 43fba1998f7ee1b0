// Kanayama + PI baseline: a worked case, the ideal-heading dynamics, anti-windup.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "firmware/fw_kanayama.h"

namespace {

fw_model kan_model() {
  fw_model m{};
  m.lookahead = 0.1f;
  m.wheel_radius = 0.05f;
  m.half_track = 0.1f;
  m.volts_per_radps = 0.2f;  // N K_b
  m.v_supply = 12.0f;
  return m;
}

}  // namespace

TEST(FwKanayama, WorkedCase) {
  // theta* = 0, p_r = (1.1, 0), pdot_r = (0.3, 0): V_r = 0.3, psi_r = 0, so
  //   q_r = p_r - L (1, 0) = (1.0, 0), theta_r = 0, v_r = 0.3, omega_r = 0.
  // Robot A = (0.98, 0.01), theta = 0.1: dx = 0.02, dy = -0.01, c = 0.9950042, s = 0.0998334
  //   e_x = c dx + s dy = 0.0199001 - 0.0009983 = 0.0189018
  //   e_y = -s dx + c dy = -0.0019967 - 0.0099500 = -0.0119467
  //   e_th = -0.1
  // Gains k_x = 2, k_y = 50, k_th = 10:
  //   v = 0.3 cos(0.1) + 2 e_x = 0.2985013 + 0.0378036 = 0.3363049
  //   w = 0 + 0.3 (50 e_y + 10 sin(-0.1)) = 0.3 (-0.5973350 - 0.9983342) = -0.4787008
  //   omega_R* = (v + R w)/r = (0.3363049 - 0.0478701)/0.05 = 5.768696
  //   omega_L* = (v - R w)/r = (0.3363049 + 0.0478701)/0.05 = 7.683500
  // PI (k_p = 0.5, k_i = 5, integrators 0), measured L = 7.0, R = 6.0 rad/s:
  //   u_L = 0.2 * 7.683500 + 0.5 * 0.683500 = 1.536700 + 0.341750 = 1.878450 V
  //   u_R = 0.2 * 5.768696 + 0.5 * (-0.231304) = 1.153739 - 0.115652 = 1.038087 V
  //   integrators after dt = 0.01: I_L = 0.0068350, I_R = -0.0023130; theta* unchanged.
  const fw_model m = kan_model();
  const fw_kan_gains g{2.0f, 50.0f, 10.0f, 0.5f, 5.0f};
  fw_kan_state st;
  fw_kan_init(&st, 0.0f);
  const fw_kin x{0.98f, 0.01f, 0.1f, 0.0f, 0.0f};
  const fw_ref ref{{1.1f, 0.0f}, {0.3f, 0.0f}, {0.0f, 0.0f}};
  const float wheels[2] = {7.0f, 6.0f};
  fw_kan_out out;
  fw_kan_step(&m, &g, &x, wheels, &ref, 0.01f, &st, &out);
  EXPECT_NEAR(out.axle.x, 1.0, 1e-6);
  EXPECT_NEAR(out.axle.v, 0.3, 1e-6);
  EXPECT_NEAR(out.e[0], 0.0189018, 1e-6);
  EXPECT_NEAR(out.e[1], -0.0119467, 1e-6);
  EXPECT_NEAR(out.e[2], -0.1, 1e-6);
  EXPECT_NEAR(out.v_cmd, 0.3363049, 1e-6);
  EXPECT_NEAR(out.omega_cmd, -0.4787008, 1e-6);
  EXPECT_NEAR(out.target_right, 5.768696, 1e-5);
  EXPECT_NEAR(out.target_left, 7.683500, 1e-5);
  EXPECT_NEAR(out.volts_left, 1.878450, 1e-5);
  EXPECT_NEAR(out.volts_right, 1.038087, 1e-5);
  EXPECT_NEAR(st.integ[0], 0.0068350, 1e-7);
  EXPECT_NEAR(st.integ[1], -0.0023130, 1e-7);
  EXPECT_NEAR(st.theta_star, 0.0, 1e-9);
  EXPECT_EQ(out.saturated, 0);
}

TEST(FwKanayama, IdealHeadingTurnsTowardThePathDirection) {
  // pdot_r = (0, 0.2): psi_r = pi/2, theta* = 0 -> v_r = 0.2 cos(pi/2) = 0,
  // omega_r = (0.2 / 0.1) sin(pi/2) = 2 rad/s; after dt = 0.01, theta* = 0.02.
  const fw_model m = kan_model();
  const fw_kan_gains g{2.0f, 50.0f, 10.0f, 0.5f, 5.0f};
  fw_kan_state st;
  fw_kan_init(&st, 0.0f);
  const fw_kin x{0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
  const fw_ref ref{{0.1f, 0.0f}, {0.0f, 0.2f}, {0.0f, 0.0f}};
  const float wheels[2] = {0.0f, 0.0f};
  fw_kan_out out;
  fw_kan_step(&m, &g, &x, wheels, &ref, 0.01f, &st, &out);
  EXPECT_NEAR(out.axle.v, 0.0, 1e-7);
  EXPECT_NEAR(out.axle.omega, 2.0, 1e-5);
  EXPECT_NEAR(st.theta_star, 0.02, 1e-6);
}

TEST(FwKanayama, AxleReferencePutsTheControlledPointOnTheReference) {
  // For any theta*, the unicycle motion (v_r, omega_r) of q_r moves C = q_r + L e(theta*)
  // exactly with pdot_r: J(theta*) (v_r, omega_r) = pdot_r, and q_r + L e(theta*) = p_r.
  std::mt19937 rng(7u);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < 200; ++i) {
    const float th = 3.1f * u(rng);
    const fw_ref ref{{u(rng), u(rng)}, {u(rng), u(rng)}, {0.0f, 0.0f}};
    fw_kan_axle_ref a;
    fw_kan_axle_reference(0.1f, th, &ref, &a);
    const float c = std::cos(th), s = std::sin(th);
    EXPECT_NEAR(a.x + 0.1f * c, ref.p[0], 1e-6);
    EXPECT_NEAR(a.y + 0.1f * s, ref.p[1], 1e-6);
    EXPECT_NEAR(c * a.v - 0.1f * s * a.omega, ref.v[0], 1e-5);
    EXPECT_NEAR(s * a.v + 0.1f * c * a.omega, ref.v[1], 1e-5);
  }
}

TEST(FwKanayama, IntegratorsHoldWhileSaturated) {
  // A far reference saturates both wheels: the commands clip at 12 V and the
  // integrators do not wind up.
  const fw_model m = kan_model();
  const fw_kan_gains g{50.0f, 50.0f, 10.0f, 5.0f, 50.0f};
  fw_kan_state st;
  fw_kan_init(&st, 0.0f);
  const fw_kin x{0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
  const fw_ref ref{{3.1f, 0.0f}, {0.5f, 0.0f}, {0.0f, 0.0f}};
  const float wheels[2] = {0.0f, 0.0f};
  fw_kan_out out;
  for (int i = 0; i < 10; ++i) fw_kan_step(&m, &g, &x, wheels, &ref, 0.01f, &st, &out);
  EXPECT_EQ(out.saturated, 1);
  EXPECT_FLOAT_EQ(out.volts_left, 12.0f);
  EXPECT_FLOAT_EQ(out.volts_right, 12.0f);
  EXPECT_FLOAT_EQ(st.integ[0], 0.0f);
  EXPECT_FLOAT_EQ(st.integ[1], 0.0f);
}

TEST(FwKanayama, SaturationKeepsTheRatioOfTheWheelCommands) {
  // A far reference ahead and to the left: the right wheel's PI output is beyond the supply,
  // the left's is not. Both are scaled together (the commanded v and omega keep their ratio),
  // the tick counts as saturated and neither integrator moves.
  const fw_model m = kan_model();
  const fw_kan_gains g{2.0f, 20.0f, 4.0f, 1.0f, 5.0f};
  fw_kan_state st;
  fw_kan_init(&st, 0.0f);
  const fw_kin x{0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
  const fw_ref ref{{0.6f, 0.3f}, {0.4f, 0.2f}, {0.0f, 0.0f}};
  const float wheels[2] = {0.0f, 0.0f};
  fw_kan_out out;
  fw_kan_step(&m, &g, &x, wheels, &ref, 0.01f, &st, &out);
  ASSERT_GT(std::fabs(out.u_right), 12.0f);
  ASSERT_LT(std::fabs(out.u_left), std::fabs(out.u_right));
  EXPECT_EQ(out.saturated, 1);
  EXPECT_FLOAT_EQ(std::fabs(out.volts_right), 12.0f);
  EXPECT_NEAR(out.volts_left / out.volts_right, out.u_left / out.u_right, 1e-5);
  EXPECT_FLOAT_EQ(st.integ[0], 0.0f);
  EXPECT_FLOAT_EQ(st.integ[1], 0.0f);
}
