// The whole firmware in a closed loop with a simulated robot (fw_harness Plant: the reduced
// dynamics with DC motors, 1 ms RK4 steps, quantised encoders, an ideal INS): tracking with
// both controllers, STOP along the path, the 3 s stop timeout.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "fw_harness.hpp"

using fwtest::Harness;
using fwtest::RefPoint;

namespace {

// Smooth speed ramp: rate(u) = 3u^2 - 2u^3 over T, then 1. Returns the path parameter s,
// its rate and second derivative for a nominal rate V.
void ramp(double t, double ramp_s, double v, double& s, double& sd, double& sdd) {
  if (t < ramp_s) {
    const double u = t / ramp_s;
    s = v * ramp_s * (u * u * u - 0.5 * u * u * u * u);
    sd = v * (3 * u * u - 2 * u * u * u);
    sdd = v * (6 * u - 6 * u * u) / ramp_s;
  } else {
    s = v * ramp_s / 2 + v * (t - ramp_s);
    sd = v;
    sdd = 0;
  }
}

// Straight line of C along +x from (L, 0).
fwtest::Trajectory line(double lookahead, double speed) {
  return [=](double t) {
    double s, sd, sdd;
    ramp(t, 1.0, speed, s, sd, sdd);
    return RefPoint{lookahead + s, 0, sd, 0, sdd, 0};
  };
}

// Counter-clockwise circle of radius rho through (L, 0), tangent to +x there.
fwtest::Trajectory circle(double lookahead, double rho, double speed) {
  return [=](double t) {
    double phi, phid, phidd;
    ramp(t, 1.0, speed / rho, phi, phid, phidd);
    const double c = std::cos(phi), s = std::sin(phi);
    return RefPoint{lookahead + rho * s,
                    rho * (1 - c),
                    rho * phid * c,
                    rho * phid * s,
                    rho * (phidd * c - phid * phid * s),
                    rho * (phidd * s + phid * phid * c)};
  };
}

struct Errors {
  double rms = 0, max = 0;  // true error of C (plant) [m]
  double est_rms = 0;       // the error the firmware sees (its estimate, fw_state.run.err) [m]
  int n = 0;
};

// True error of C (plant truth) against the firmware's reference, at every control tick
// (the plant state the tick saw) after `settle` seconds, over `seconds`.
Errors run_and_measure(Harness& h, double seconds, double settle) {
  Errors e;
  double sum = 0, est_sum = 0;
  const int steps = static_cast<int>(seconds * 1000);
  for (int i = 0; i < steps; ++i) {
    h.run_streaming_ms(1);
    float p[2], tt;
    if (h.fw.last_tick_us != h.hal.now_us) continue;  // not a control tick
    if (i * 0.001 < settle || !fw_current_reference(&h.fw, p, &tt)) continue;
    const double l = h.plant.robot.lookahead;
    const double ex = h.plant.x + l * std::cos(h.plant.theta) - p[0];
    const double ey = h.plant.y + l * std::sin(h.plant.theta) - p[1];
    const double err = std::hypot(ex, ey);
    sum += err * err;
    e.max = std::max(e.max, err);
    est_sum += std::pow(h.fw.run.err[0], 2) + std::pow(h.fw.run.err[1], 2);
    ++e.n;
  }
  e.rms = e.n ? std::sqrt(sum / e.n) : 0;
  e.est_rms = e.n ? std::sqrt(est_sum / e.n) : 0;
  return e;
}

}  // namespace

TEST(FwClosedLoop, H2TracksACircleWithAnExactModel) {
  Harness h(0, true);
  h.configure(fwtest::make_params(h.plant.robot), fwtest::make_h2_gains(0.2f, 1.0f, 4.0f));
  h.set_trajectory(circle(h.plant.robot.lookahead, 0.5, 0.3), 20, 500);  // 10 s
  h.start(0);
  const Errors e = run_and_measure(h, 9.0, 3.0);
  std::cout << "H2 circle: true rms " << e.rms * 1e3 << " mm, max " << e.max * 1e3
            << " mm; estimated rms " << e.est_rms * 1e3 << " mm over " << e.n
            << " ticks; saturated ticks " << h.fw.stats.saturated_ticks << "\n";
  ASSERT_GT(e.n, 500);
  // Exact model: the law holds its own estimate of C to a fraction of a millimetre; the
  // true error is then mostly odometry drift (encoder quantisation, 4.4 mrad per count).
  EXPECT_LT(e.est_rms, 0.0005);
  EXPECT_LT(e.rms, 0.002);
  EXPECT_LT(e.max, 0.005);
  EXPECT_TRUE(h.events(RL_EV_UNDERRUN_STOP).empty());
  EXPECT_TRUE(h.events(RL_EV_WATCHDOG_STOP).empty());
  EXPECT_EQ(h.fw.stats.tx_dropped_telemetry, 0u);
  // The robot's own telemetry error agrees with the truth to within the estimate's drift.
  const auto t = h.last_telemetry();
  ASSERT_TRUE(t);
  EXPECT_LT(std::hypot(t->err_x * 1e-4, t->err_y * 1e-4), 0.01);
}

TEST(FwClosedLoop, KanayamaPiTracksACircle) {
  Harness h(0, true);
  h.configure(fwtest::make_params(h.plant.robot), fwtest::make_kanayama_gains());
  h.set_trajectory(circle(h.plant.robot.lookahead, 0.5, 0.3), 20, 500);
  h.start(0);
  const Errors e = run_and_measure(h, 9.0, 3.0);
  std::cout << "Kanayama+PI circle: true rms " << e.rms * 1e3 << " mm, max " << e.max * 1e3
            << " mm; estimated rms " << e.est_rms * 1e3 << " mm\n";
  ASSERT_GT(e.n, 500);
  EXPECT_LT(e.est_rms, 0.002);
  EXPECT_LT(e.rms, 0.005);
  EXPECT_TRUE(h.last_telemetry()->flags & RL_TF_CTRL_KANAYAMA);
}

TEST(FwClosedLoop, StopDeceleratesAlongThePathAndComesToRest) {
  Harness h(0, true);
  h.configure(fwtest::make_params(h.plant.robot), fwtest::make_h2_gains(0.2f, 1.0f, 4.0f));
  h.set_trajectory(line(h.plant.robot.lookahead, 0.4), 20, 1000);
  h.start(0);
  h.run_streaming_ms(2000);  // cruising at 0.4 m/s after the 1 s ramp
  float p[2], tt;
  ASSERT_EQ(fw_current_reference(&h.fw, p, &tt), 1);
  const uint16_t s = h.stop(1000);  // 1 m/s^2
  const double x_stop = p[0];
  std::vector<double> xs{p[0]};
  int stopped_after_ms = -1;
  for (int ms = 10; ms <= 1500; ms += 10) {
    h.run_streaming_ms(10);
    if (fw_current_reference(&h.fw, p, &tt)) {
      xs.push_back(p[0]);
      EXPECT_NEAR(p[1], 0.0, 1e-6);  // along the path
    } else if (stopped_after_ms < 0) {
      stopped_after_ms = ms;
    }
  }
  ASSERT_TRUE(h.ack_for(s));
  // Reference speed from 10 ms differences: never increases, drops about 0.01 m/s per tick.
  std::vector<double> speed;
  for (size_t i = 1; i < xs.size(); ++i) speed.push_back((xs[i] - xs[i - 1]) / 0.01);
  for (size_t i = 1; i < speed.size(); ++i) EXPECT_LE(speed[i], speed[i - 1] + 1e-3) << i;
  ASSERT_GT(speed.size(), 30u);
  EXPECT_NEAR(speed[0], 0.4 - 0.01, 0.015);
  EXPECT_NEAR(speed[19], 0.4 - 0.20, 0.015);  // 200 ms after STOP: 0.4 - 1.0 * 0.2
  // Stopping distance of the reference: v^2 / (2 a) = 0.16 / 2 = 0.08 m.
  EXPECT_NEAR(xs.back() - x_stop, 0.08, 0.01);
  ASSERT_GT(stopped_after_ms, 0);
  EXPECT_LT(stopped_after_ms, 1000);
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_STOPPED);
  ASSERT_EQ(h.events(RL_EV_STOPPED).size(), 1u);
  EXPECT_EQ(h.events(RL_EV_STOPPED)[0].arg, FW_STOP_CAUSE_COMMAND);
  EXPECT_EQ(h.events(RL_EV_STOPPED)[0].detail, 0u);  // not by the timeout
  EXPECT_FLOAT_EQ(h.hal.volts_left, 0.0f);
  EXPECT_LT(std::abs(h.plant.v), 0.02);
}

TEST(FwClosedLoop, WatchdogStopIsAControlledStop) {
  Harness h(0, true);
  h.configure(fwtest::make_params(h.plant.robot), fwtest::make_h2_gains(0.2f, 1.0f, 4.0f));
  h.set_trajectory(line(h.plant.robot.lookahead, 0.3), 20, 1000);
  h.start(0);
  h.run_streaming_ms(2000);
  const double x0 = h.plant.x;
  h.run_ms(1500);  // the ground falls silent
  ASSERT_EQ(h.events(RL_EV_WATCHDOG_STOP).size(), 1u);
  EXPECT_EQ(fw_robot_state(&h.fw), RL_ST_STOPPED);
  // 500 ms more at 0.3 m/s, then v^2/(2 a) = 0.09/2 = 0.045 m at the default 1 m/s^2.
  EXPECT_NEAR(h.plant.x - x0, 0.15 + 0.045, 0.02);
  EXPECT_LT(std::abs(h.plant.v), 0.02);
}

TEST(FwClosedLoop, AStopThatCannotCompleteEndsAtZeroVoltsAfterThreeSeconds) {
  // No plant: the encoders are driven by hand as if the robot were being pushed at a steady
  // 0.31 m/s whatever the motors do, so the estimate never comes to rest.
  Harness h;
  h.configure(fwtest::make_params(fwtest::Robot{}), fwtest::make_h2_gains());
  h.set_trajectory(line(0.08, 0.1), 20, 1000);
  h.start(0);
  h.run_streaming_ms(100);
  const uint32_t stop_ms = h.fw.time_ms;
  h.stop(5000);
  bool stopped = false;
  uint32_t stopped_ms = 0;
  for (int ms = 0; ms < 4000 && !stopped; ++ms) {
    h.hal.enc_left += (ms % 10 == 0) ? 24 : 0;  // 24 counts / 10 ms = 0.314 m/s
    h.hal.enc_right += (ms % 10 == 0) ? 24 : 0;
    h.run_streaming_ms(1);
    if (fw_robot_state(&h.fw) == RL_ST_STOPPED) {
      stopped = true;
      stopped_ms = h.fw.time_ms;
    }
  }
  ASSERT_TRUE(stopped);
  EXPECT_GE(stopped_ms - stop_ms, 3000u);
  EXPECT_LE(stopped_ms - stop_ms, 3015u);
  EXPECT_EQ(h.events(RL_EV_STOPPED).back().detail, 1u);  // ended by the timeout
  EXPECT_FLOAT_EQ(h.hal.volts_left, 0.0f);
  EXPECT_FLOAT_EQ(h.hal.volts_right, 0.0f);
}
