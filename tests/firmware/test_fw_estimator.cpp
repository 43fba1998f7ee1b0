// Estimator: odometry worked by hand, heading fusion with a gyro bias, the low-pass.
#include <gtest/gtest.h>

#include <cmath>

#include "firmware/fw_estimator.h"

namespace {

fw_model est_model() {
  fw_model m{};
  m.wheel_radius = 0.03f;
  m.half_track = 0.075f;
  m.rad_per_count = static_cast<float>(2 * M_PI / 1440.0);
  return m;
}

fw_ins_reading no_ins() {
  return fw_ins_reading{0, 0, 0, 0, 0};
}

}  // namespace

TEST(FwEstimator, StraightLineFromEqualCounts) {
  // 24 counts per 10 ms on both wheels: dphi = 24 * 2pi/1440 = 0.104720 rad,
  // ds = r dphi = 0.03 * 0.104720 = 3.14159 mm per tick; 100 ticks = 0.314159 m;
  // v = 0.314159 m/s, wheel rate 10.472 rad/s once the low-pass has settled.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  const fw_ins_reading ins = no_ins();
  for (int k = 1; k <= 100; ++k) fw_est_update(&e, &m, 24 * k, 24 * k, &ins, 0.01f);
  EXPECT_NEAR(e.kin.x, 0.314159, 1e-5);
  EXPECT_NEAR(e.kin.y, 0.0, 1e-9);
  EXPECT_NEAR(e.kin.theta, 0.0, 1e-9);
  EXPECT_NEAR(e.kin.v, 0.314159, 1e-4);
  EXPECT_NEAR(e.wheel_rate[0], 10.472, 1e-3);
  EXPECT_EQ(e.enc[1], 2400);
}

TEST(FwEstimator, SpinInPlaceFromOppositeCounts) {
  // Right +12, left -12 counts per tick: dtheta = r (dphi_R - dphi_L)/(2R)
  //   = 0.03 * 2 * 0.0523599 / 0.15 = 0.0209440 rad per tick; 50 ticks = 1.047198 rad.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  const fw_ins_reading ins = no_ins();
  for (int k = 1; k <= 50; ++k) fw_est_update(&e, &m, -12 * k, 12 * k, &ins, 0.01f);
  EXPECT_NEAR(e.kin.theta, 1.047198, 1e-5);
  EXPECT_NEAR(e.kin.x, 0.0, 1e-9);
  EXPECT_NEAR(e.kin.omega, 2.09440, 1e-3);
}

TEST(FwEstimator, LowPassFirstStepMatchesTheCutOff) {
  // fc = 15 Hz: tau = 1/(2 pi 15) = 10.610 ms, a = 10/(10 + 10.610) = 0.48519:
  // the first tick of a 0.314159 m/s step reads 0.48519 * 0.314159 = 0.152427 m/s.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  const fw_ins_reading ins = no_ins();
  fw_est_update(&e, &m, 24, 24, &ins, 0.01f);
  EXPECT_NEAR(e.kin.v, 0.152427, 2e-6);
}

TEST(FwEstimator, GyroBiasIsLearnedAtRest) {
  // At rest (no encoder counts): the gyro reads a 0.05 rad/s bias, the INS yaw a constant
  // 0.3 rad. After FW_REST_MS (10 ticks of 10 ms) the bias is low-passed with tau = 0.1 s: after 1
  // s it is 0.05 (1 - (1 - a)^90), a = 0.01/0.11, i.e. within 1e-4; the heading never moves, and
  // the INS absolute yaw is not used for it.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  const fw_ins_reading ins{0.3f, 0.05f, 0.0f, 0.0f, 1};
  double max_dev = 0;
  for (int k = 0; k < 100; ++k) {  // 1 s
    fw_est_update(&e, &m, 0, 0, &ins, 0.01f);
    max_dev = std::max(max_dev, std::abs(static_cast<double>(e.kin.theta)));
  }
  EXPECT_NEAR(e.gyro_bias, 0.05, 1e-4);
  // Before rest is declared (10 ticks) the gyro is integrated through the filter: at most
  // 10 ticks of 0.05 rad/s = 5 mrad.
  EXPECT_LT(max_dev, 0.005);
}

TEST(FwEstimator, GyroBiasIsLearnedFromTheWheelsWhileMoving) {
  // Driving straight (equal counts, odometric heading 0) with a gyro bias of 0.05 rad/s the
  // bias estimate converges through the complementary filter (wc = 1 rad/s, critically damped:
  // time constant 1 s) and the heading returns to 0; its peak excursion is b/(wc e) =
  // 0.05/(1 * 2.718) = 0.0184 rad.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  const fw_ins_reading ins{0.0f, 0.05f, 0.0f, 0.0f, 1};
  double max_dev = 0;
  for (int k = 1; k <= 2000; ++k) {  // 20 s
    fw_est_update(&e, &m, 24 * k, 24 * k, &ins, 0.01f);
    max_dev = std::max(max_dev, std::abs(static_cast<double>(e.kin.theta)));
  }
  EXPECT_NEAR(e.gyro_bias, 0.05, 1e-4);
  EXPECT_NEAR(e.kin.theta, 0.0, 1e-4);
  EXPECT_LT(max_dev, 0.020);
  EXPECT_GT(max_dev, 0.016);
}

TEST(FwEstimator, HeadingFollowsTheGyroShortTerm) {
  // A spin at 1 rad/s for 1 s where gyro and wheels agree (12 counts per tick each way:
  // 0.0209440 rad per tick, i.e. 2.0944 rad/s... so use 6 counts: 1.0472 rad/s) and the gyro
  // reads the same 1.0472 rad/s: the innovation stays 0, theta = 1.0472 rad without lag.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  for (int k = 1; k <= 100; ++k) {
    const fw_ins_reading ins{0.0f, 1.047198f, 0.0f, 0.0f, 1};
    fw_est_update(&e, &m, -6 * k, 6 * k, &ins, 0.01f);
  }
  EXPECT_NEAR(e.kin.theta, 1.047198, 1e-4);
  EXPECT_NEAR(e.kin.omega, 1.047198, 1e-3);
  EXPECT_NEAR(e.gyro_bias, 0.0, 1e-5);
}

TEST(FwEstimator, InsYawNoiseDoesNotReachTheHeading) {
  // Driving straight with an INS whose absolute yaw is wildly wrong (+-0.5 rad alternating):
  // the heading comes from gyro and wheels only, so it stays at 0.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  for (int k = 1; k <= 500; ++k) {
    const fw_ins_reading ins{(k % 2) ? 0.5f : -0.5f, 0.0f, 0.0f, 0.0f, 1};
    fw_est_update(&e, &m, 24 * k, 24 * k, &ins, 0.01f);
  }
  EXPECT_NEAR(e.kin.theta, 0.0, 1e-9);
  EXPECT_NEAR(e.kin.y, 0.0, 1e-9);
}
