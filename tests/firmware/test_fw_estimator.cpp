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
  // At rest (no encoder counts since init): the gyro reads a 0.05 rad/s bias, the INS yaw a
  // constant 0.3 rad. The bias is the running mean of the readings (then a low-pass, tau 0.1 s):
  // after 1 s it is 0.05; the heading never moves, and the INS absolute yaw is not used for it.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  const fw_ins_reading ins{0.3f, 0.05f, 0.0f, 0.0f, 1};
  double max_dev = 0;
  for (int k = 0; k < 100; ++k) {  // 1 s
    fw_est_update(&e, &m, 0, 0, &ins, 0.01f);
    max_dev = std::max(max_dev, std::abs(static_cast<double>(e.kin.theta)));
  }
  EXPECT_NEAR(e.gyro_bias, 0.05, 1e-6);
  // Never moved since init: at rest from the first tick, so the heading holds throughout (before
  // issue 11's fix, 10 ticks of 0.05 rad/s went into it first: 2.7 mrad).
  EXPECT_EQ(max_dev, 0.0);
}

TEST(FwEstimator, GyroBiasIsKnownAfterAFewTicksAtRestFromInit) {
  // A constant 0.02 rad/s bias, no noise: the running mean has it exactly from the first rest
  // sample, so a START 50 ms after power-up finds it known. Before (low-pass only, tau 0.1 s, and
  // rest only after 100 ms without counts) it was 0 at 50 ms and 63 % of it at 200 ms.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  const fw_ins_reading ins{0.0f, 0.02f, 0.0f, 0.0f, 1};
  for (int k = 0; k < 5; ++k) fw_est_update(&e, &m, 0, 0, &ins, 0.01f);
  EXPECT_NEAR(e.gyro_bias, 0.02, 1e-7);
  EXPECT_EQ(e.kin.theta, 0.0f);
  // After motion (counts), rest again needs FW_REST_MS without a count, then the low-pass.
  fw_est_update(&e, &m, 1, 1, &ins, 0.01f);
  EXPECT_EQ(e.rest_ms, 0u);
}

TEST(FwEstimator, CreepBelowOneCountWhileDrivenIsNotLearnedAsBias) {
  // The bias (0.01 rad/s) is learned at rest; then a run holds the start point with the motors
  // on (driven) and the robot turns slowly, -0.002 rad/s, without one encoder count in 0.3 s (at
  // 0.1 m half track that is 0.06 mm at each wheel, under the 0.15 mm of one count). The gyro
  // reads 0.01 - 0.002 = 0.008 rad/s. That is not rest: the bias stays 0.01 and the heading
  // follows the turn (the wheels' zero pulls it back at wc = 1 rad/s: after 0.3 s it is about
  // -0.002 (0.3 - 0.3^2 ...) ~ -0.5 mrad). Before issue 11's fix the estimator took those ticks for
  // rest: the bias went to 0.0081 and the heading stayed 0 while the robot turned.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  const fw_ins_reading still{0.0f, 0.01f, 0.0f, 0.0f, 1};
  for (int k = 0; k < 50; ++k) fw_est_update(&e, &m, 0, 0, &still, 0.01f);
  ASSERT_NEAR(e.gyro_bias, 0.01, 1e-6);
  e.driven = 1;
  const fw_ins_reading turning{0.0f, 0.008f, 0.0f, 0.0f, 1};
  for (int k = 0; k < 30; ++k) fw_est_update(&e, &m, 0, 0, &turning, 0.01f);
  EXPECT_NEAR(e.gyro_bias, 0.01, 2e-4);
  EXPECT_LT(e.kin.theta, -3e-4);
  EXPECT_GT(e.kin.theta, -6e-4);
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
