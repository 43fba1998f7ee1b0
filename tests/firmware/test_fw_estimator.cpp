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

fw_ins_reading no_ins() { return fw_ins_reading{0, 0, 0, 0, 0}; }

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

TEST(FwEstimator, GyroBiasIsLearnedFromTheInsYaw) {
  // At rest: the INS yaw reads a constant 0.3 rad, its gyro reads a 0.05 rad/s bias.
  // The complementary filter (wc = 0.5 rad/s, critically damped) learns b -> 0.05 and keeps
  // the heading at the start heading (offset captured at the first reading).
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  const fw_ins_reading ins{0.3f, 0.05f, 0.0f, 0.0f, 1};
  double max_dev = 0;
  for (int k = 0; k < 3000; ++k) {  // 30 s
    fw_est_update(&e, &m, 0, 0, &ins, 0.01f);
    max_dev = std::max(max_dev, std::abs(static_cast<double>(e.kin.theta)));
  }
  EXPECT_NEAR(e.gyro_bias, 0.05, 1e-4);
  EXPECT_NEAR(e.kin.theta, 0.0, 1e-4);
  // Peak excursion of a critically damped loop with a rate bias: b/(wc e) = 0.05/(0.5 e)
  // = 0.0368 rad; the heading never strays further than that.
  EXPECT_LT(max_dev, 0.04);
  EXPECT_GT(max_dev, 0.03);
}

TEST(FwEstimator, HeadingFollowsTheGyroShortTerm) {
  // At rest first (offset captured with yaw 0), then 1 rad/s for 1 s with a consistent INS
  // yaw: the innovation stays 0 and theta = 1.0 rad, omega = 1 rad/s, without lag.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  const fw_ins_reading still{0.0f, 0.0f, 0.0f, 0.0f, 1};
  fw_est_update(&e, &m, 0, 0, &still, 0.01f);
  for (int k = 1; k <= 100; ++k) {
    const fw_ins_reading ins{0.01f * k, 1.0f, 0.0f, 0.0f, 1};
    fw_est_update(&e, &m, 0, 0, &ins, 0.01f);
  }
  EXPECT_NEAR(e.kin.theta, 1.0, 1e-4);
  EXPECT_NEAR(e.kin.omega, 1.0, 1e-3);
  EXPECT_NEAR(e.gyro_bias, 0.0, 1e-5);
}
