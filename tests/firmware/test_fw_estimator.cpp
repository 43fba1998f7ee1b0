// Estimator: odometry worked by hand, heading fusion with a gyro bias, the velocity observers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "firmware/fw_estimator.h"
#include "fw_harness.hpp"
#include "robotlink/messages.h"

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
  float wr[2];
  fw_est_wheel_rates(&e, &m, wr);
  EXPECT_NEAR(wr[0], 10.472, 1e-3);
  EXPECT_NEAR(wr[1], 10.472, 1e-3);
  EXPECT_EQ(e.enc[1], 2400);
}

TEST(FwEstimator, LongLineOdometryKeepsFloatRoundingBelow2e4OfTheDistance) {
  // The odometry adds each tick's few millimetres to a float (32-bit) position: beyond a few
  // metres that sum's rounding is not zero on average. A 20 m line at 0.2 m/s and 100 Hz with
  // the counts of 1440-count encoders (the emulator's floor(phi cpr / 2pi + phase), the same
  // phase on both wheels so that the heading stays exactly 0), r = 0.035 m, against the
  // encoders' own distance, n x 2pi r / cpr, in double: measured 0.009 mm at 4 m,
  // 1.81 mm at 20 m (the README, "The emulator").
  fw_model m = est_model();
  m.wheel_radius = 0.035f;
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  const fw_ins_reading ins = no_ins();
  const double per_count = 2 * M_PI / 1440.0;
  const double metres_per_count = 0.035 * per_count;
  double off_at_4m = 0, off_at_20m = 0;
  for (int k = 1; k <= 10000; ++k) {
    const double phi = 0.2 * 0.01 * k / 0.035;
    const auto n = static_cast<int32_t>(std::floor(phi / per_count + 0.25));
    fw_est_update(&e, &m, n, n, &ins, 0.01f);
    const double off = static_cast<double>(e.kin.x) - n * metres_per_count;
    if (k == 2000) off_at_4m = off;
    if (k == 10000) off_at_20m = off;
  }
  std::cout << "odometry - encoder distance: " << off_at_4m * 1e3 << " mm at 4 m, "
            << off_at_20m * 1e3 << " mm at 20 m\n";
  EXPECT_LT(std::abs(off_at_4m), 0.05e-3);
  EXPECT_LT(std::abs(off_at_20m), 2e-4 * 20.0);
  EXPECT_NEAR(e.kin.y, 0.0, 1e-9);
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

TEST(FwEstimator, ObserverWithoutAModelTracksAConstantSpeedWithItsPoles) {
  // No volts (a = 0): a rate tracker whose three error poles sit at p = exp(-40 * 0.01) = 0.6703.
  // A 0.314159 m/s step from rest: the first tick reads l2 * ds = 1.5 (1-p)^2 (1+p) / dt * ds
  //   = 1.5 * 0.108689 * 1.670320 / 0.01 * 3.14159e-3 = 0.085551 m/s;
  // the error then dies as k^2 p^k: below 1e-4 of the step after 50 ticks (0.5 s).
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  const fw_ins_reading ins = no_ins();
  fw_est_update(&e, &m, 24, 24, &ins, 0.01f);
  EXPECT_NEAR(e.kin.v, 0.085551, 2e-6);
  for (int k = 2; k <= 50; ++k) fw_est_update(&e, &m, 24 * k, 24 * k, &ins, 0.01f);
  EXPECT_NEAR(e.kin.v, 0.314159, 3e-5);
  EXPECT_NEAR(e.obs_b[0], 0.0, 1e-2);
  // At the 20 ms period wo dt = 0.8 is capped at FW_VEL_OBS_MAX_WT = 0.4: the same p, l2 half as
  // large: the first tick of the same speed (6.28319 mm per tick) reads 27.2318 / 2 * 6.28319e-3.
  fw_estimator e20;
  fw_est_init(&e20, 0, 0);
  fw_est_update(&e20, &m, 48, 48, &ins, 0.02f);
  EXPECT_NEAR(e20.kin.v, 0.085551, 2e-6);
}

namespace {

// A speed step on the harness's plant (reduced dynamics with DC motors, RK4 at 1 kHz, 1440-count
// encoders), the estimator ticking at 100 Hz with the volts it was given. Returns the
// observer's and a 15 Hz low-pass of ds/dt's (the estimator before issue 12, computed here
// from the same counts) effective lag: integral of (v_true - v_est) dt over the step divided by
// the final speed [s], and the largest |v_true - v_est| after settling (t > 0.6 s) [m/s].
struct StepFigures {
  double obs_lag_s = 0, lpf_lag_s = 0, obs_settled_err = 0, lpf_settled_err = 0, obs_max_err = 0;
  double v_final = 0;
};

StepFigures speed_step(const fwtest::Robot& plant_robot, const fwtest::Robot& model_robot,
                       float volts) {
  const rl_set_params params = fwtest::make_params(model_robot);
  fw_model m;
  fw_model_from_params(&params, &m);
  fwtest::Plant plant;
  plant.robot = plant_robot;
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  const fw_ins_reading ins = no_ins();
  const double tau = 1.0 / (2 * M_PI * 15.0);
  const double a = 0.01 / (0.01 + tau);
  double lpf = 0;
  int32_t last = 0;
  StepFigures f;
  float u[2] = {0.0f, 0.0f};
  for (int k = 0; k < 100; ++k) {  // 1 s, the step at 0.1 s
    for (int i = 0; i < 10; ++i) plant.step(0.001, u[0], u[1]);
    const int32_t cl = plant.counts_left();
    const int32_t cr = plant.counts_right();
    fw_est_update_u(&e, &m, cl, cr, &ins, u, 0.01f);
    const double ds = 0.5 * model_robot.r * (cl + cr - last) * 2 * M_PI / model_robot.cpr;
    last = cl + cr;
    lpf += a * (ds / 0.01 - lpf);
    const double v_true = plant.v;
    f.obs_lag_s += (v_true - e.kin.v) * 0.01;
    f.lpf_lag_s += (v_true - lpf) * 0.01;
    f.obs_max_err = std::max(f.obs_max_err, std::abs(v_true - e.kin.v));
    if (k >= 60) {
      f.obs_settled_err = std::max(f.obs_settled_err, std::abs(v_true - e.kin.v));
      f.lpf_settled_err = std::max(f.lpf_settled_err, std::abs(v_true - lpf));
    }
    if (k == 9) u[0] = u[1] = volts;  // the command of this tick acts over the next step
  }
  f.v_final = plant.v;
  f.obs_lag_s /= plant.v;
  f.lpf_lag_s /= plant.v;
  return f;
}

}  // namespace

TEST(FwEstimator, ObserverFollowsASpeedStepWithMuchLessLagThanTheLowPass) {
  // 4 V on both wheels from rest, the model exact: about 0.38 m/s after 1 s (mechanical time
  // constant ~0.1 s). The low-pass of ds/dt lags by its time constant plus half a tick
  // (10.6 + 5 = 15.6 ms); the observer, driven by the same volts, by under 2 ms.
  const fwtest::Robot robot;
  const StepFigures f = speed_step(robot, robot, 4.0f);
  std::cout << "speed step: final " << f.v_final << " m/s, lag observer " << f.obs_lag_s * 1e3
            << " ms, low-pass " << f.lpf_lag_s * 1e3 << " ms; max |err| observer "
            << f.obs_max_err * 1e3 << " mm/s, settled observer " << f.obs_settled_err * 1e3
            << " mm/s, low-pass " << f.lpf_settled_err * 1e3 << " mm/s\n";
  EXPECT_GT(f.v_final, 0.3);
  EXPECT_NEAR(f.lpf_lag_s, 0.0156, 0.002);
  EXPECT_LT(std::abs(f.obs_lag_s), 0.002);
  EXPECT_LT(std::abs(f.obs_lag_s), f.lpf_lag_s / 5);
  // Less noise too: the counts' quantization (one count: 0.13 mm at the wheel, 6.5 mm/s per
  // count and tick at one wheel) goes through l2 instead of 1/dt.
  EXPECT_LT(f.obs_settled_err, f.lpf_settled_err);
}

TEST(FwEstimator, ObserverWithAWrongMotorModelHasABoundedBias) {
  // The plant's torque constant 20 % low, mass 20 % high, rotor inertia 30 % high, resistance
  // 10 % high, against the model told: the model's acceleration is wrong by tens of percent
  // all through the step. The disturbance state takes it up: after settling no bias beyond the
  // quantization, during the step a bounded error, and the lag still far below the low-pass's.
  const fwtest::Robot model;
  fwtest::Robot plant = model;
  plant.kt *= 0.8;
  plant.kb *= 0.8;
  plant.m *= 1.2;
  plant.jm *= 1.3;
  plant.ra *= 1.1;
  const StepFigures f = speed_step(plant, model, 4.0f);
  std::cout << "wrong model: final " << f.v_final << " m/s, lag observer " << f.obs_lag_s * 1e3
            << " ms, low-pass " << f.lpf_lag_s * 1e3 << " ms; max |err| observer "
            << f.obs_max_err * 1e3 << " mm/s, settled observer " << f.obs_settled_err * 1e3
            << " mm/s, low-pass " << f.lpf_settled_err * 1e3 << " mm/s\n";
  EXPECT_LT(std::abs(f.obs_lag_s), f.lpf_lag_s / 2);
  EXPECT_LT(f.obs_max_err, 0.1 * f.v_final);
  EXPECT_LT(f.obs_settled_err, 0.01);
}

TEST(FwEstimator, GyroBiasIsLearnedAtRest) {
  // At rest (no encoder counts since init): the gyro reads a 0.05 rad/s bias, the INS yaw a
  // constant 0.3 rad. The bias is the running mean of the readings (then a low-pass, tau 0.1 s):
  // after 1 s it is 0.05; the heading never moves (the INS yaw goes into the yaw offset).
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

TEST(FwEstimator, InsYawIsNotUsedBeforeItIsAligned) {
  // Driving from the first tick (never at rest, so no offset could be averaged) with an INS
  // whose absolute yaw is wildly wrong (+-0.5 rad alternating): the heading comes from gyro and
  // wheels only, so it stays at 0.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  for (int k = 1; k <= 500; ++k) {
    const fw_ins_reading ins{(k % 2) ? 0.5f : -0.5f, 0.0f, 0.0f, 0.0f, 1};
    fw_est_update(&e, &m, 24 * k, 24 * k, &ins, 0.01f);
  }
  EXPECT_EQ(e.yaw_n, 0u);
  EXPECT_NEAR(e.kin.theta, 0.0, 1e-9);
  EXPECT_NEAR(e.kin.y, 0.0, 1e-9);
}

namespace {

// n ticks at rest (no counts) with the INS reading yaw = yaw(k), gyro = rate.
template <class Yaw>
void rest(fw_estimator& e, const fw_model& m, int n, Yaw yaw, float rate = 0.0f) {
  for (int k = 0; k < n; ++k) {
    const fw_ins_reading ins{yaw(k), rate, 0.0f, 0.0f, 1};
    fw_est_update(&e, &m, e.enc[0], e.enc[1], &ins, 0.01f);
  }
}

}  // namespace

TEST(FwEstimator, YawOffsetIsAveragedAtRestNotTakenFromOneSample) {
  // At rest the INS reads 0.3 rad with +-0.01 rad of (deterministic) noise, and two wild
  // readings: the very first one (+1.5 rad) and one in the middle (-2.0 rad). The offset is the
  // average of the median-of-three: 0.3 to within the noise's mean, neither wild reading in it.
  // Taken from the first sample, as the firmware did before the INS was dropped (issue 12), it
  // would be 1.8 rad.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  rest(e, m, 101, [](int k) {
    if (k == 0) return 1.8f;
    if (k == 37) return -1.7f;
    return 0.3f + ((k % 2) ? 0.01f : -0.01f);
  });
  EXPECT_NEAR(e.yaw_offset, 0.3, 1e-3);
  EXPECT_GE(e.yaw_n, FW_YAW_ALIGN_MIN);
  EXPECT_EQ(e.kin.theta, 0.0f);  // the heading holds at rest
  // A single sample is never enough: after 2 readings nothing is averaged yet, and the INS yaw
  // does not steer the heading before FW_YAW_ALIGN_MIN of them.
  fw_estimator f;
  fw_est_init(&f, 0, 0);
  rest(f, m, 2, [](int) { return 1.0f; });
  EXPECT_EQ(f.yaw_n, 0u);
}

TEST(FwEstimator, InsYawRemovesTheWheelsHeadingDrift) {
  // Aligned at rest (INS yaw 0.3 rad in its frame), then driving straight while the wheels
  // count a turn (the left wheel 3 % small: 24 counts right, 23.3 left on average: 0.0021 rad
  // per tick from the wheels) and gyro and INS say no turn: after 10 s the wheels alone would
  // have the heading at 2.1 rad; the estimate stays at 0 (the INS's), and the position goes
  // straight ahead.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  rest(e, m, 50, [](int) { return 0.3f; });
  int32_t l = 0, r = 0;
  for (int k = 1; k <= 1000; ++k) {
    r += 24;
    l += (k % 10 < 3) ? 23 : 24;  // 23.7 on average... the drift of a small left wheel
    const fw_ins_reading ins{0.3f, 0.0f, 0.0f, 0.0f, 1};
    fw_est_update(&e, &m, l, r, &ins, 0.01f);
  }
  EXPECT_NEAR(e.kin.theta, 0.0, 2e-3);
  EXPECT_NEAR(e.kin.y, 0.0, 5e-3);
  EXPECT_NEAR(e.kin.x, 3.1, 0.05);
}

TEST(FwEstimator, GyroBiasIsTrackedAgainstTheInsYawWhileMoving) {
  // Aligned at rest with no bias; then the bias becomes 0.02 rad/s while the robot drives
  // straight (INS yaw constant). The filter (wc = 1 rad/s, critically damped) takes the bias
  // up and the heading back to the INS's: after 30 s the bias is 0.02 and the heading 0; its
  // peak excursion is b / (wc e) = 0.02 / (1 * 2.718) = 0.0074 rad.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  rest(e, m, 50, [](int) { return -0.4f; });
  ASSERT_NEAR(e.gyro_bias, 0.0, 1e-7);
  double max_dev = 0;
  for (int k = 1; k <= 3000; ++k) {
    const fw_ins_reading ins{-0.4f, 0.02f, 0.0f, 0.0f, 1};
    fw_est_update(&e, &m, 24 * k, 24 * k, &ins, 0.01f);
    max_dev = std::max(max_dev, std::abs(static_cast<double>(e.kin.theta)));
  }
  EXPECT_NEAR(e.gyro_bias, 0.02, 1e-4);
  EXPECT_NEAR(e.kin.theta, 0.0, 1e-4);
  EXPECT_LT(max_dev, 0.0080);
  EXPECT_GT(max_dev, 0.0065);
}

TEST(FwEstimator, InsTimeoutFallsBackToTheWheelsWithAnEventAndComesBack) {
  // Aligned at rest, then a spin at 1.0472 rad/s (6 counts per tick each way) with gyro and INS
  // agreeing. The INS stops answering for 0.5 s: EVENT INS_LOST once, after FW_INS_TIMEOUT_MS
  // (detail: the ms without a reading); the heading goes on with the wheels alone. The wheels
  // here agree with the truth, so when the INS answers again in the same frame the rejoin finds
  // no offset: after FW_INS_REJOIN_MS of readings EVENT INS_RESTORED arg 0, and the INS yaw
  // steers the heading again.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  rest(e, m, 50, [](int) { return 0.5f; });
  const float w = 1.047198f;
  int lost = 0, restored = 0, lost_at = -1, restored_at = -1;
  for (int k = 1; k <= 200; ++k) {
    const bool dropped = k > 50 && k <= 100;
    const fw_ins_reading ins{fw_wrap_angle(0.5f + w * 0.01f * static_cast<float>(k)), w, 0.0f, 0.0f,
                             static_cast<uint8_t>(dropped ? 0 : 1)};
    fw_est_update(&e, &m, -6 * k, 6 * k, &ins, 0.01f);
    if (e.event == RL_EV_INS_LOST) {
      ++lost;
      lost_at = k;
      EXPECT_EQ(e.event_detail, FW_INS_TIMEOUT_MS);
    } else if (e.event == RL_EV_INS_RESTORED) {
      ++restored;
      restored_at = k;
      EXPECT_EQ(e.event_arg, 0u);
      EXPECT_LT(e.event_detail, 5u);  // mrad
    }
    e.event = 0;  // the caller sends and clears it
    EXPECT_NEAR(e.kin.theta, fw_wrap_angle(w * 0.01f * static_cast<float>(k)), 2e-3) << k;
    if (k == 110) {
      EXPECT_EQ(e.ins_lost, 1u);  // answering again, not yet trusted
    }
  }
  EXPECT_EQ(lost, 1);
  EXPECT_EQ(lost_at, 55);  // 5 ticks of 10 ms without a reading
  EXPECT_EQ(restored, 1);
  EXPECT_EQ(restored_at, 120);  // 20 readings, 200 ms
  EXPECT_EQ(e.ins_lost, 0u);
  EXPECT_NEAR(e.yaw_offset, 0.5, 1e-3);
}

TEST(FwEstimator, InsBackInAnotherFrameIsRealigned) {
  // The INS comes back after a dropout 1 rad off (its own reset): the mean innovation over the
  // rejoin is beyond FW_INS_REFRAME_RAD, so the offset moves by it (EVENT INS_RESTORED arg 1,
  // detail 1000 mrad) and the heading does not jump to the INS's new frame.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  rest(e, m, 50, [](int) { return 0.2f; });
  for (int k = 0; k < 10; ++k) {  // 100 ms without a reading
    const fw_ins_reading none{0.0f, 0.0f, 0.0f, 0.0f, 0};
    fw_est_update(&e, &m, 0, 0, &none, 0.01f);
  }
  EXPECT_EQ(e.ins_lost, 1u);
  e.event = 0;
  rest(e, m, 30, [](int) { return 1.2f; });
  EXPECT_EQ(e.ins_lost, 0u);
  EXPECT_EQ(e.event, RL_EV_INS_RESTORED);
  EXPECT_EQ(e.event_arg, 1u);
  EXPECT_NEAR(e.event_detail, 1000, 2);
  EXPECT_NEAR(e.yaw_offset, 1.2, 1e-3);
  EXPECT_EQ(e.kin.theta, 0.0f);
}

TEST(FwEstimator, ResetPoseCarriesTheYawAlignment) {
  // Aligned at rest with the INS at 0.3 rad, then a turn to heading 0.8 (INS 1.1), then a HELLO
  // resets the pose: the heading is 0 in the new frame and the offset 1.1, so the INS yaw goes
  // on agreeing with it without a new alignment.
  const fw_model m = est_model();
  fw_estimator e;
  fw_est_init(&e, 0, 0);
  rest(e, m, 50, [](int) { return 0.3f; });
  e.kin.theta = 0.8f;
  fw_est_reset_pose(&e);
  EXPECT_EQ(e.kin.theta, 0.0f);
  EXPECT_NEAR(e.yaw_offset, 1.1, 1e-6);
  for (int k = 1; k <= 100; ++k) {
    const fw_ins_reading ins{1.1f, 0.0f, 0.0f, 0.0f, 1};
    fw_est_update(&e, &m, 24 * k, 24 * k, &ins, 0.01f);
  }
  EXPECT_NEAR(e.kin.theta, 0.0, 1e-6);
}
