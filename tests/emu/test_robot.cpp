// The emulated robot between the firmware's HAL and the plant: the actuation delay, the check
// that the plant is stable at the emulator's step, and whole runs with every effect on.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "emu_fixture.hpp"

namespace ground {
namespace {

using test::config_path;
using test::EmuRun;
using ::testing::HasSubstr;

struct Sample {
  double t, commanded, applied;
};

// A nominal circle with `delay_ms` of actuation delay, sampled every plant step.
std::vector<Sample> delayed_run(double delay_ms, double* rms = nullptr,
                                Outcome* outcome = nullptr) {
  EmuRun r("nominal");
  nlohmann::json j = jsonconf::load_file(config_path("scenarios/nominal.json"));
  j["actuation_delay_ms"] = delay_ms;
  r.scenario = emu::make_scenario(j, "nominal+delay", r.robot);
  r.session = std::make_unique<Session>(r.cfg);
  r.robot_emu = std::make_unique<emu::EmuRobot>(r.scenario);
  emu::InProcessOptions opt;
  opt.truth_every_s = 1e-3;
  r.run = std::make_unique<emu::InProcessRun>(*r.session, *r.robot_emu, r.scenario, opt);
  std::vector<Sample> out;
  RunningStats err;
  r.run->on_truth = [&](const emu::Truth& t) {
    out.push_back({t.t_s, t.volts_left, r.robot_emu->plant().applied_left_v()});
    if (t.has_ref && t.traj_time_s >= r.cfg.settle_s && r.session->phase() == Phase::kRunning)
      err.add(t.err_m);
  };
  r.run->run();
  if (rms) *rms = err.rms();
  if (outcome) *outcome = r.session->outcome();
  // The plant's steps, split at the commands' due times, still add up to the virtual time.
  EXPECT_NEAR(r.robot_emu->plant().time_s(), out.back().t + 1e-3, 1e-9);
  return out;
}

TEST(EmuRobot, ActuationDelayShiftsTheCommandsExactly) {
  // The firmware commands on its control ticks (whole milliseconds). A command issued at t_c
  // reaches the plant at t_c + 7.5 ms, inside the plant step [t, t + 1 ms] that holds it; the
  // sample at t (after that step) shows the last command issued at or before t + 1 ms - 7.5 ms,
  // i.e. at or before t - 7 ms: the commanded volts sampled 7 steps earlier.
  const std::vector<Sample> s = delayed_run(7.5);
  ASSERT_GT(s.size(), 10000u);
  int compared = 0, nonzero = 0;
  for (std::size_t i = 7; i < s.size(); ++i) {
    const double want = std::clamp(s[i - 7].commanded, -12.0, 12.0);
    ASSERT_EQ(s[i].applied, want) << "at t = " << s[i].t;
    ++compared;
    nonzero += s[i].applied != 0;
  }
  EXPECT_GT(nonzero, 5000);
  EXPECT_GT(compared, 10000);
  // And the commanded volts did change while the old ones were still applied.
  int lagging = 0;
  for (const Sample& x : s) lagging += x.applied != std::clamp(x.commanded, -12.0, 12.0);
  EXPECT_GT(lagging, 500);
}

TEST(EmuRobot, OneTickOfActuationDelayStillTracks) {
  // DESIGN section 7: one tick (10 ms) of actuation delay must stay stable. On the nominal
  // robot the circle completes and tracks to a few millimetres (no delay: well under 2 mm).
  double rms = 0;
  Outcome outcome{};
  delayed_run(10, &rms, &outcome);
  EXPECT_EQ(outcome, Outcome::kCompleted);
  EXPECT_LT(rms, 0.01) << rms;
  std::printf("circle nominal, 10 ms actuation delay: true rms %.3f mm\n", rms * 1e3);
}

TEST(EmuRobot, RefusesAPlantThatIsUnstableAtItsStep) {
  // 1 degree of backlash with a stiff tanh friction: the motor side alone in the play is stable
  // only below 2.78 * 4.5e-4 / (0.1 / 0.05 + 0.018) = 0.62 ms (test_plant_effects).
  const RobotConfig robot = RobotConfig::load(config_path("robot.json"));
  const emu::Scenario s = emu::make_scenario(
      jsonconf::parse(R"({"plant": {"backlash_deg": 1, "coulomb_friction_nm": 0.1}})", "s"),
      "stiff", robot);
  EXPECT_THAT(
      [&] { emu::EmuRobot bot(s); },
      ::testing::ThrowsMessage<ConfigError>(HasSubstr(
          "stiff: plant: RK4 is stable for steps below 0.62 ms only, the emulator steps 1 ms")));
}

TEST(EmuRobot, EveryEffectOnTheCircleAndTheSquareComplete) {
  for (const char* traj :
       {R"({"kind": "circle"})", R"({"kind": "square", "corner_radius_m": 0.1})"}) {
    EmuRun r("all_effects", traj);
    ASSERT_EQ(r.scenario.plant.model_kind(), PlantModelKind::kHybrid);
    const auto res = r.go();
    EXPECT_EQ(r.session->outcome(), Outcome::kCompleted) << r.session->outcome_text();
    EXPECT_GT(r.truth_after_settle.count(), 500u);
    // Completed, not diverged. The true error is large (measured 75 mm on the circle, 117 mm on
    // the square) and it is the estimator's, not the plant's: the robot-reported error stays
    // below a millimetre while odometry with 2 % and 0.5 % wrong wheels, a 2 % wrong track and
    // slipping corners drifts away from the truth (reference scenario alone: 0.3 mm).
    EXPECT_LT(r.truth_after_settle.rms(), 0.25) << traj;
    const Plant& p = r.robot_emu->plant();
    EXPECT_GT(p.impact_loss_j(), 0.0);  // the gears engaged at least once
    EXPECT_GT(p.battery_loss_j(), 0.0);
    std::printf(
        "%s, every effect: true rms %.3f mm max %.3f mm, %.1f s virtual in %.1f ms (%.0fx)\n", traj,
        r.truth_after_settle.rms() * 1e3, r.truth_after_settle.max() * 1e3, res.virtual_s,
        res.wall_s * 1e3, res.speedup());
  }
}

TEST(EmuRobot, PopulationDrawZeroCompletes) {
  EmuRun r("population");
  EXPECT_EQ(r.scenario.plant.model_kind(), PlantModelKind::kReduced);
  const auto res = r.go();
  EXPECT_EQ(r.session->outcome(), Outcome::kCompleted) << r.session->outcome_text();
  EXPECT_LT(r.truth_after_settle.rms(), 0.05);  // measured 22 mm: odometry with unequal wheels
  std::printf("circle, population draw 0: true rms %.3f mm (%.0fx)\n",
              r.truth_after_settle.rms() * 1e3, res.speedup());
}

// The largest gaps, over the running phase's control ticks, between what the firmware's law read
// (its estimate after the tick: nothing writes it between the law and the next tick) and the
// truth of the same instant, on the reference circle with the scenario's controller_state.
struct EstimateGap {
  double pos = 0, theta = 0, v = 0, omega = 0;  // [m], [rad], [m/s], [rad/s]
  int ticks = 0;
  Outcome outcome{};
};

EstimateGap reference_circle_estimate_gap(const char* controller_state) {
  EmuRun r("reference");
  nlohmann::json j = jsonconf::load_file(config_path("scenarios/reference.json"));
  j["controller_state"] = controller_state;
  r.scenario = emu::make_scenario(j, "reference+state", r.robot);
  r.start();
  EstimateGap g;
  r.run->on_truth = [&](const emu::Truth& t) {
    if (!r.robot_emu->ticked_now() || r.session->phase() != Phase::kRunning) return;
    const fw_kin& k = r.robot_emu->firmware().est.kin;
    g.pos = std::max(g.pos, std::hypot(k.x - t.x, k.y - t.y));
    g.theta = std::max(g.theta, std::abs(std::remainder(k.theta - t.theta, 2 * std::numbers::pi)));
    g.v = std::max(g.v, std::abs(k.v - t.v));
    g.omega = std::max(g.omega, std::abs(k.omega - t.omega));
    ++g.ticks;
  };
  r.go();
  g.outcome = r.session->outcome();
  return g;
}

TEST(EmuRobot, TruthFedControlReadsTheTrueStateAtEveryTick) {
  // controller_state "truth": at every control tick the law reads the plant's state of that
  // instant, rounded to float: within 1e-6 m of a pose within 1 m of the origin (float's ulp
  // there is 6e-8), 1e-6 rad, 1e-6 m/s and rad/s.
  const EstimateGap truth = reference_circle_estimate_gap("truth");
  EXPECT_EQ(truth.outcome, Outcome::kCompleted);
  EXPECT_GT(truth.ticks, 1500);  // the circle's running phase: 17 s at 100 Hz
  EXPECT_LT(truth.pos, 1e-6);
  EXPECT_LT(truth.theta, 1e-6);
  EXPECT_LT(truth.v, 1e-6);
  EXPECT_LT(truth.omega, 1e-6);
  // The control: the same run with the estimate (the default) is off the truth by what the
  // reference robot's sensors leave (measured 1.2 mm, 3.9 mrad, 65 mm/s, 0.049 rad/s at worst).
  const EstimateGap est = reference_circle_estimate_gap("estimate");
  EXPECT_EQ(est.outcome, Outcome::kCompleted);
  EXPECT_GT(est.ticks, 1500);
  EXPECT_GT(est.pos, 1e-4);
  EXPECT_GT(est.theta, 1e-3);
  EXPECT_GT(est.v, 1e-2);
  EXPECT_GT(est.omega, 1e-2);
  std::printf(
      "reference circle, largest estimate - truth at the ticks: truth-fed %.2g m %.2g rad "
      "%.2g m/s %.2g rad/s; estimate-fed %.2g m %.2g rad %.2g m/s %.2g rad/s\n",
      truth.pos, truth.theta, truth.v, truth.omega, est.pos, est.theta, est.v, est.omega);
}

// The INS accelerometer against the truth: a run of `traj_json` on the nominal scenario (a
// noiseless INS at A), sampling the truth every plant step and, at every control tick, the reading
// the firmware took there (fw_state est.ins).
struct AccelCheck {
  double fwd_reported = 0;  // [m/s] sum over the ticks of |ax T|
  double fwd_true = 0;      // [m/s] sum over the ticks of |v_k - v_k-1|
  double fwd_drift = 0;     // [m/s] max over the ticks of |sum ax T - (v_k - v_0)|
  double fwd_peak = 0;      // [m/s] max |v_k - v_0|
  double lat_reported = 0;  // [m/s] sum of ay T
  double lat_true = 0;      // [m/s] integral of omega v dt (trapezoid over the plant steps)
  int ticks = 0;
};

AccelCheck accel_check(const std::string& traj_json) {
  EmuRun r("nominal", traj_json);
  r.session = std::make_unique<Session>(r.cfg);
  r.robot_emu = std::make_unique<emu::EmuRobot>(r.scenario);
  emu::InProcessOptions opt;
  opt.truth_every_s = 1e-3;
  r.run = std::make_unique<emu::InProcessRun>(*r.session, *r.robot_emu, r.scenario, opt);
  AccelCheck c;
  bool have_tick = false, have_step = false;
  emu::Truth last_tick, last_step;
  double v0 = 0, sum_ax = 0;
  r.run->on_truth = [&](const emu::Truth& t) {
    if (have_step)
      c.lat_true += 0.5 * (t.t_s - last_step.t_s) * (t.omega * t.v + last_step.omega * last_step.v);
    have_step = true;
    last_step = t;
    if (!r.robot_emu->ticked_now()) return;
    const fw_ins_reading& ins = r.robot_emu->firmware().est.ins;
    if (have_tick) {
      const double T = t.t_s - last_tick.t_s;  // the reading's sample: since the last tick
      sum_ax += ins.ax_mps2 * T;
      c.fwd_reported += std::abs(ins.ax_mps2 * T);
      c.fwd_true += std::abs(t.v - last_tick.v);
      c.fwd_drift = std::max(c.fwd_drift, std::abs(sum_ax - (t.v - v0)));
      c.fwd_peak = std::max(c.fwd_peak, std::abs(t.v - v0));
      c.lat_reported += ins.ay_mps2 * T;
      ++c.ticks;
    } else {
      v0 = t.v;
      c.lat_true = 0;  // both sums from the first tick on
    }
    have_tick = true;
    last_tick = t;
  };
  r.run->run();
  EXPECT_EQ(r.session->outcome(), Outcome::kCompleted) << r.session->outcome_text();
  return c;
}

TEST(EmuRobot, TheInsAccelerometerIntegratesToTheTruthsSpeedChange) {
  // A strapdown accelerometer reports the mean over its sample (delta-v / T), so that its
  // readings times their sample periods add up to the speed change: sum |ax T| = sum |dv| over
  // the ticks, and the running sum of ax T follows v - v0, to float rounding of the readings.
  // The instantaneous acceleration at the end of each 10 ms hold, where the back EMF has brought
  // it below the hold's mean, gave 92 % of it on the identification run's logs (issue 14).
  const AccelCheck id = accel_check(R"({"kind": "ident"})");
  ASSERT_GT(id.ticks, 1000);
  ASSERT_GT(id.fwd_true, 1.0);  // the ident run accelerates and brakes many times
  EXPECT_NEAR(id.fwd_reported / id.fwd_true, 1.0, 0.01);
  EXPECT_LT(id.fwd_drift, 0.01 * id.fwd_peak);
  // Lateral, on the circle: sum ay T against the integral of omega v (the centripetal
  // acceleration of A; ay = v omega at A for a rigid robot).
  const AccelCheck circle = accel_check(R"({"kind": "circle"})");
  ASSERT_GT(circle.lat_true, 1.0);
  EXPECT_NEAR(circle.lat_reported / circle.lat_true, 1.0, 0.01);
  std::printf(
      "INS accelerometer: ident run sum |ax T| / sum |dv| = %.5f (%.3f m/s), running sum "
      "off v - v0 by %.2g m/s at most (peak %.3f m/s); circle sum ay T / int omega v = "
      "%.5f\n",
      id.fwd_reported / id.fwd_true, id.fwd_true, id.fwd_drift, id.fwd_peak,
      circle.lat_reported / circle.lat_true);
}

TEST(EmuRobot, TruthPairsStateAndReferenceOfTheSameInstant) {
  // An exact model (nominal: plant = robot.json), an ideal plant and ideal sensors (the robot
  // told the same 1e6-count encoders the plant has: 0.2 um of wheel travel a count, a
  // noiseless INS), on a straight line at constant speed V = 0.3 m/s. At constant speed on a
  // line the held volts of each 10 ms tick are exactly the steady-state ones, so the law sits
  // at numerical zero. A truth that pairs the plant state of t + 1 ms with the reference of t
  // shows an along-track error of V x 1 ms = 0.3 mm; the same instant shows < 0.01 mm.
  EmuRun r("nominal", R"({"kind": "line", "length_m": 3.0, "speed_mps": 0.3})");
  r.robot.encoder_cpr = 1'000'000;
  nlohmann::json j = jsonconf::load_file(config_path("scenarios/nominal.json"));
  j["encoder_cpr"] = 1'000'000;
  r.scenario = emu::make_scenario(j, "nominal+fine-encoders", r.robot);
  r.cfg.params = to_wire(r.robot);
  r.start();
  RunningStats cruise;
  std::size_t with_ref = 0;
  const auto& traj = *r.cfg.trajectory;
  r.run->on_truth = [&](const emu::Truth& t) {
    if (!t.has_ref || r.session->phase() != Phase::kRunning) return;
    ++with_ref;
    // Cruise: the reference at full speed and not accelerating (the ramps excluded), 1 s after
    // the ramp up ended so the start transient has died out.
    const RefSample s = traj.sample(t.traj_time_s);
    const RefSample before = traj.sample(t.traj_time_s - 1.0);
    if (std::abs(s.v.norm() - 0.3) < 1e-9 && std::abs(before.v.norm() - 0.3) < 1e-9 &&
        s.a.norm() < 1e-9)
      cruise.add(t.err_m);
  };
  r.go();
  ASSERT_EQ(r.session->outcome(), Outcome::kCompleted) << r.session->outcome_text();
  EXPECT_GT(with_ref, 500u);
  ASSERT_GT(cruise.count(), 200u);  // 3 m at 0.3 m/s: ~8 s of cruise, 1 s of it skipped
  EXPECT_LT(cruise.max(), 1e-5) << "true error on the cruise: max " << cruise.max() * 1e3
                                << " mm, rms " << cruise.rms() * 1e3 << " mm";
  std::printf("line at 0.3 m/s, exact model and sensors: true error max %.4f mm rms %.4f mm\n",
              cruise.max() * 1e3, cruise.rms() * 1e3);
}

}  // namespace
}  // namespace ground
