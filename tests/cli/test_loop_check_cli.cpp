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

TEST(LoopCheckCli, OneTickOfActuationDelayFails) {
  // With the velocity observers (issue 12) H2 on the circle passes one tick of delay (0.973,
  // unsaturated; the reference robot runs it with 0 % of the ticks saturated) and the line
  // fails as unstable (1.018); with the 15 Hz low-pass both saturated.
  const nlohmann::json j = loop_json("--actuation-delay-ticks 1");
  EXPECT_FALSE(j.at("pass").get<bool>());
  EXPECT_EQ(j.at("actuation_delay_ms").get<double>(), 10.0);
  for (const auto& c : j.at("cases")) {
    if (c.at("name") == "line") {
      EXPECT_FALSE(c.at("pass").get<bool>());
      EXPECT_GE(c.at("spectral_radius").get<double>(), 1.0);
    } else {
      EXPECT_TRUE(c.at("pass").get<bool>()) << c.at("name");
      EXPECT_EQ(c.at("saturated_ticks").get<int>(), 0);
    }
  }
  EXPECT_THAT(j.at("reason").get<std::string>(), HasSubstr("line: unstable ("));
  // The same in ms.
  const Result r = ground("gains " + kGains + " --actuation-delay-ms 10");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.out, HasSubstr("actuation delay 10 ms"));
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
