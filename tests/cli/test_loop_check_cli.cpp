// The discrete-time loop check (src/cli/loop_check.hpp) through the real binary: `ground
// gains` at the robot's conditions and at the cases the issue names (25 Hz control, one tick of
// actuation delay), its bad options, and `ground tx` refusing failing gains unless --force.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "support.hpp"

namespace {

using ground::test::ground;
using ground::test::scratch;
using ::testing::HasSubstr;
using Result = ground::test::ShellResult;

const std::string kGains = std::string(GROUND_SOURCE_DIR) + "/config/gains.json";

nlohmann::json loop_json(const std::string& args) {
  const Result r = ground("gains " + kGains + " --json " + args);
  EXPECT_TRUE(r.code == 0 || r.code == 1) << r.err;
  return nlohmann::json::parse(r.out).at("loop_check");
}

TEST(LoopCheckCli, DefaultGainsPassAt100Hz) {
  const Result r = ground("gains " + kGains);
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_THAT(r.out,
              HasSubstr("discrete-time loop (H2, control period 10 ms, actuation delay 0 ms"));
  EXPECT_THAT(r.out, HasSubstr("  [pass] line ("));
  EXPECT_THAT(r.out, HasSubstr("  [pass] circle ("));
  EXPECT_THAT(r.out, HasSubstr("result: all checks pass"));
}

TEST(LoopCheckCli, H2SlowestModeIsTheLookaheadPointsHeading) {
  // The identified loop's slowest pole is the heading's internal dynamics of look-ahead point
  // control, theta_dot ~ -(v / L) theta: |lambda| = exp(-T v / L) = exp(-0.01 0.2 / 0.08) =
  // 0.97531 (T 10 ms, cruise 0.2 m/s, L 0.08 m), on the line and the circle alike.
  const nlohmann::json j = loop_json("");
  EXPECT_TRUE(j.at("pass").get<bool>());
  EXPECT_EQ(j.at("control_period_ms").get<double>(), 10.0);
  ASSERT_EQ(j.at("cases").size(), 2u);
  for (const auto& c : j.at("cases")) {
    // The largest pole the 150-tick response resolves (slower ones are listed apart).
    double resolved = 0;
    for (const auto& m : c.at("magnitudes"))
      if (m.get<double>() < std::pow(0.5, 1.0 / 150))
        resolved = std::max(resolved, m.get<double>());
    EXPECT_NEAR(resolved, std::exp(-0.01 * 0.2 / 0.08), 0.002) << c.at("name");
    EXPECT_NEAR(c.at("margin").get<double>(), 1 - c.at("spectral_radius").get<double>(), 1e-12);
    EXPECT_EQ(c.at("saturated_ticks").get<int>(), 0);
    EXPECT_LT(c.at("fit_residual").get<double>(), 0.05);
  }
}

TEST(LoopCheckCli, BaselineIsCheckedTheSameWay) {
  // Kanayama's lateral error, critically damped at omega_n = v_r sqrt(ky) = 0.2 * 10 = 2 rad/s:
  // a double pole at exp(-0.01 * 2) = 0.9802 per 10 ms tick (the wheel PI loops move it a
  // little): below the 0.99 that fails. On the circle the wheel PIs, closed on the velocity
  // observers' rates (issue 12), move it further: 0.9895 measured (0.9824 with the low-pass).
  const nlohmann::json j = loop_json("--controller kanayama_pi");
  EXPECT_EQ(j.at("controller"), "kanayama_pi");
  EXPECT_TRUE(j.at("pass").get<bool>());
  for (const auto& c : j.at("cases")) {
    const double rho = c.at("spectral_radius").get<double>();
    if (c.at("name") == "line") {
      EXPECT_NEAR(rho, std::exp(-0.01 * 2), 0.005);
    } else {
      EXPECT_GT(rho, std::exp(-0.01 * 2) - 0.005) << c.at("name");
      EXPECT_LT(rho, 0.99) << c.at("name");
    }
  }
  // A threshold below it fails it, with the reason named.
  const Result r = ground("gains " + kGains + " --controller kanayama_pi --threshold 0.98");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.out, HasSubstr("nearly unstable (max |lambda| 0.98"));
  EXPECT_THAT(r.out, HasSubstr(">= 0.98)"));
}

TEST(LoopCheckCli, TwentyFiveHertzFails) {
  // 40 ms control: H2's s-loop time constants (14-18 ms) are shorter than the period.
  const Result r = ground("gains " + kGains + " --control-period-ms 40");
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_THAT(r.out, HasSubstr("control period 40 ms"));
  EXPECT_THAT(r.out, HasSubstr("  [FAIL] line ("));
  EXPECT_THAT(r.out, HasSubstr("  [FAIL] circle ("));
  EXPECT_THAT(r.out, HasSubstr("saturated ("));
  // With the velocity observers (issue 12) the line is the unstable one (1.024), the circle
  // saturated (before them: the circle unstable, 1.002).
  EXPECT_THAT(r.out, HasSubstr("line: unstable (max |lambda|"));
}

TEST(LoopCheckCli, OneTickOfActuationDelayPassesItsFittedPolesAboveOneRefuted) {
  // With the velocity observers (issue 12) H2 runs one tick of delay (the reference robot:
  // 0.691 mm, no tick saturated). On the line ERA fits two poles >= 1 (1.018 with 2e-7 of the
  // response's energy, 1.001 beside the slow heading mode), which failed the check as
  // "unstable" until the longer runs: over 600 ticks the response grows only x1.2 (the
  // lateral offset of the dead-reckoned position the pulse left), where an unstable mode at least
  // doubles. So they are refuted and listed, not judged.
  const nlohmann::json j = loop_json("--actuation-delay-ticks 1");
  EXPECT_TRUE(j.at("pass").get<bool>()) << j.at("reason");
  EXPECT_EQ(j.at("actuation_delay_ms").get<double>(), 10.0);
  for (const auto& c : j.at("cases")) {
    EXPECT_LT(c.at("spectral_radius").get<double>(), 0.99) << c.at("name");
    EXPECT_EQ(c.at("saturated_ticks").get<int>(), 0) << c.at("name");
    if (c.at("name") == "line") {
      EXPECT_GE(c.at("fitted_spectral_radius").get<double>(), 1.0);
      ASSERT_FALSE(c.at("refuted_magnitudes").empty());
      EXPECT_GE(c.at("refuted_magnitudes")[0].get<double>(), 1.0);
      EXPECT_EQ(c.at("confirm_ticks").get<int>(), 4 * c.at("ticks").get<int>());
      EXPECT_LT(c.at("confirm_growth").get<double>(), 2.0);
    }
  }
  const Result r = ground("gains " + kGains + " --actuation-delay-ms 10");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("actuation delay 10 ms"));
  EXPECT_THAT(r.out, HasSubstr(">= 1 refuted: over 600 ticks the response changes x"));
  // So `ground tx` runs an emulated robot with that delay without --force.
  const std::string sc = scratch("delay10.json");
  ground::test::write_file(sc, R"({"description": "one tick of delay", "actuation_delay_ms": 10})");
  const Result tx = ground("tx --emulate --traj line --length 0.5 --scenario " + sc + " --log " +
                           scratch("delay10.grlog"));
  EXPECT_EQ(tx.code, 0) << tx.err;
  EXPECT_THAT(tx.err, ::testing::Not(HasSubstr("loop check fails")));
}

TEST(LoopCheckCli, FiftyHertzH2FailsOnTheFrictionlessModelWithAHalvedPulse) {
  // At 20 ms H2's loop on the model (no friction) grows: even a 0.375 V pulse (3 V halved three
  // times, each saturating a wheel where the nominal does not) drives a wheel to the supply,
  // and the nominal emulated circle saturates on 47 % of its ticks (the reference robot's
  // friction damps it: 0 %). H2i and Kanayama+PI pass there.
  const nlohmann::json j = loop_json("--control-period-ms 20");
  EXPECT_FALSE(j.at("pass").get<bool>());
  const auto& line = j.at("cases")[0];
  EXPECT_EQ(line.at("name"), "line");
  EXPECT_DOUBLE_EQ(line.at("pulse_v").get<double>(), 3.0 / 8);
  EXPECT_GT(line.at("saturated_ticks").get<int>(), 0);
  EXPECT_THAT(j.at("reason").get<std::string>(), HasSubstr("line: saturated ("));
  EXPECT_TRUE(loop_json("--control-period-ms 20 --controller h2i").at("pass").get<bool>());
  EXPECT_TRUE(loop_json("--control-period-ms 20 --controller kanayama_pi").at("pass").get<bool>());
}

TEST(LoopCheckCli, ALightlyDampedOscillationFailsThoughItDoesNotHalveInTheWindow) {
  // Kanayama with ktheta 0.5, ky 400: the lateral error's damping ratio ktheta / (2 sqrt(ky))
  // is 0.0125, a 4 rad/s oscillation with |lambda| 0.9999 per tick. It does not halve within
  // the 150 ticks, which once made it a "slow pole, not judged" and passed it; it oscillates
  // through about a cycle there, so it is resolved and judged. With 30 ms of delay the fit
  // puts it at 1.0000, the longer runs show it neither growing nor decaying: "undamped".
  const std::string gains = scratch("undamped_gains.json");
  {
    nlohmann::json g =
        nlohmann::json::parse(ground::test::slurp(kGains), nullptr, true, /*ignore_comments=*/true);
    g["controller"] = "kanayama_pi";
    g["kanayama"]["ktheta"] = 0.5;
    g["kanayama"]["ky"] = 400.0;
    ground::test::write_file(gains, g.dump());
  }
  Result r = ground("gains " + gains);
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_THAT(r.out, HasSubstr("line: nearly unstable (max |lambda| 0.999"));
  EXPECT_THAT(r.out, HasSubstr("circle: nearly unstable (max |lambda| 0.999"));
  r = ground("gains " + gains + " --actuation-delay-ms 30");
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_THAT(r.out, HasSubstr("line: undamped (max |lambda| 1.0000: an oscillation that over "
                               "600 ticks neither grows nor decays"));
}

TEST(LoopCheckCli, BadOptionsAreNamed) {
  // Each bad value: exit 2, nothing run, the option named.
  struct Case {
    const char* args;
    const char* says;
  };
  for (const Case& c : {
           Case{"--control-period-ms nan", "\"nan\" is not a number"},
           Case{"--control-period-ms -10", "--control-period-ms"},
           Case{"--control-period-ms 60", "--control-period-ms"},
           Case{"--control-period-ms 10.5", "control period 10.5 ms: not a whole number of ms"},
           Case{"--actuation-delay-ms -1", "--actuation-delay-ms"},
           Case{"--actuation-delay-ms inf", "\"inf\" is not a number"},
           Case{"--actuation-delay-ticks 1 --actuation-delay-ms 5", "excludes"},
           Case{"--threshold 0", "--threshold"},
       }) {
    const Result r = ground("gains " + kGains + " " + c.args);
    EXPECT_EQ(r.code, 2) << c.args << ": " << r.out << r.err;
    EXPECT_THAT(r.err, HasSubstr(c.says)) << c.args;
    EXPECT_EQ(r.out, "") << c.args;
  }
}

TEST(LoopCheckCli, NoLoopCheckSkipsIt) {
  const Result r = ground("gains " + kGains + " --no-loop-check --control-period-ms 40");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("discrete-time loop: not checked (--no-loop-check)"));
}

TEST(LoopCheckCli, TxRefusesFailingGainsUnlessForced) {
  // An emulated robot at 40 ms control: the check at the run's conditions fails, tx refuses
  // (exit 2, nothing run, no log); --force runs it (a completed run: exit 0) with a warning.
  const std::string sc = scratch("p40.json");
  ground::test::write_file(sc, R"({"description": "25 Hz control", "control_period_ms": 40})");
  const std::string log = scratch("p40.grlog");
  const std::string base = "tx --emulate --traj circle --scenario " + sc + " --log " + log;
  const Result refused = ground(base);
  EXPECT_EQ(refused.code, 2) << refused.err;
  EXPECT_THAT(refused.err,
              HasSubstr("the discrete-time loop check fails (h2, control period 40 ms"));
  EXPECT_THAT(refused.err, HasSubstr("--force runs anyway"));
  EXPECT_FALSE(std::filesystem::exists(log));
  const Result forced = ground(base + " --force");
  EXPECT_EQ(forced.code, 0) << forced.err;
  EXPECT_THAT(forced.err, HasSubstr("(--force: running anyway)"));
  EXPECT_TRUE(std::filesystem::exists(log));
  // The default scenario passes and says so (at -v: debug).
  const Result ok = ground("tx -v --emulate --traj circle --log " + scratch("ok.grlog"));
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_THAT(ok.err, HasSubstr("discrete-time loop check: pass (max |lambda| 0.9"));
}

}  // namespace
