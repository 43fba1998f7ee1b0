// The ground session against the emulated robot (the real firmware on the simulated plant)
// in virtual time: whole runs, their metrics, and what the link impairments do.
#include <gtest/gtest.h>

#include "emu_fixture.hpp"

using ground::test::EmuRun;
using namespace ground;

TEST(InProcess, CircleNominalH2Completes) {
  EmuRun r("nominal");
  const auto res = r.go();
  EXPECT_EQ(r.session->outcome(), Outcome::kCompleted) << r.session->outcome_text();
  // A 0.5 m circle at 0.2 m/s with ramps: about 17.6 s of reference.
  EXPECT_GT(res.virtual_s, r.cfg.trajectory->duration());
  EXPECT_LT(res.virtual_s, r.cfg.trajectory->duration() + 3.0);
  EXPECT_GT(r.truth_after_settle.count(), 1000u);
  EXPECT_LT(r.truth_after_settle.rms(), 0.002) << "true RMS error " << r.truth_after_settle.rms();
  const LinkStats& l = r.session->link();
  EXPECT_EQ(l.decoder.crc_errors, 0u);
  EXPECT_EQ(l.rx_seq_gaps, 0u);
  EXPECT_EQ(l.samples_resent, 0u);
  EXPECT_GT(l.rtt_ms.size(), 10u);
  std::printf("circle nominal: true rms %.3f mm max %.3f mm, %.1f s virtual in %.1f ms (%.0fx)\n",
              r.truth_after_settle.rms() * 1e3, r.truth_after_settle.max() * 1e3, res.virtual_s,
              res.wall_s * 1e3, res.speedup());
}

namespace {

// A whole circle with the scenario's control_period_ms (told to the robot by robot_for): the run
// completes and the firmware ticks at that period, counted over 5 s of running virtual time.
void control_period_run(std::uint16_t period_ms, Controller controller) {
  EmuRun r("nominal", R"({"kind": "circle"})", controller);
  nlohmann::json j = jsonconf::load_file(ground::test::config_path("scenarios/nominal.json"));
  j["control_period_ms"] = period_ms;
  r.scenario = emu::make_scenario(j, "nominal at " + std::to_string(period_ms) + " ms", r.robot);
  const RobotConfig told = emu::robot_for(r.scenario, r.robot);
  ASSERT_EQ(told.control_period_ms, period_ms);
  ASSERT_GE(told.telemetry_period_ms, period_ms);  // raised to the control period if needed
  r.cfg.params = to_wire(told);
  r.start();
  std::uint32_t ticks_at_5 = 0, ticks_at_10 = 0;
  const auto truth = r.run->on_truth;
  r.run->on_truth = [&](const emu::Truth& t) {
    truth(t);
    const std::uint32_t ticks = fw_get_stats(&r.robot_emu->firmware())->control_ticks;
    if (std::abs(t.t_s - 5.0) < 1e-6) ticks_at_5 = ticks;
    if (std::abs(t.t_s - 10.0) < 1e-6) ticks_at_10 = ticks;
  };
  r.go();
  EXPECT_EQ(r.session->outcome(), Outcome::kCompleted) << r.session->outcome_text();
  EXPECT_EQ(r.robot_emu->firmware().control_period_ms, period_ms);
  // 5 s of virtual time at period_ms: 5000 / period_ms ticks (5 s is a whole number of periods
  // of 20 and 40 ms, so the window holds exactly that many).
  EXPECT_EQ(ticks_at_10 - ticks_at_5, 5000u / period_ms) << period_ms << " ms";
  EXPECT_EQ(fw_get_stats(&r.robot_emu->firmware())->control_overruns, 0u);
  EXPECT_GT(r.truth_after_settle.count(), 100u);
  // Stable and tracking: well under the 0.25 m the bench calls diverged.
  EXPECT_LT(r.truth_after_settle.rms(), 0.02) << "true RMS " << r.truth_after_settle.rms();
  std::printf("circle nominal, %s, control every %u ms: %u ticks in 5 s, true rms %.3f mm\n",
              controller_name(controller), period_ms, ticks_at_10 - ticks_at_5,
              r.truth_after_settle.rms() * 1e3);
}

}  // namespace

TEST(InProcess, CircleAtFiftyHertzControlCompletesTickingEvery20Ms) {
  control_period_run(20, Controller::kH2);
  control_period_run(20, Controller::kKanayamaPi);
}

TEST(InProcess, CircleAtTwentyFiveHertzControlCompletesTickingEvery40Ms) {
  control_period_run(40, Controller::kH2);
  control_period_run(40, Controller::kKanayamaPi);
}
