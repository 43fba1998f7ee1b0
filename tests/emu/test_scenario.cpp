// Scenarios: the new fields, their documentation, and populations (fields drawn from
// distributions): determinism per (seed, k), bounds, statistics, named errors, draw 0 for
// single runs, drawn scenarios that replay from their header.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "emu_fixture.hpp"
#include "ground/emu/scenario.hpp"

namespace ground::emu {
namespace {

using test::config_path;
using ::testing::HasSubstr;

RobotConfig robot() {
  return RobotConfig::load(config_path("robot.json"));
}

std::string error_of(const std::string& json_text) {
  try {
    Population::from_json(jsonconf::parse(json_text, "pop"), "pop", robot());
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "accepted";
}

TEST(Scenario, EveryFieldIsDocumentedInTheHeader) {
  std::ifstream in(std::string(GROUND_SOURCE_DIR) + "/include/ground/emu/scenario.hpp");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string header = ss.str();
  ASSERT_GT(header.size(), 1000u);
  // The name as a word of the comment (not inside a longer name).
  auto named = [&](const std::string& name) {
    for (std::size_t p = header.find(name); p != std::string::npos; p = header.find(name, p + 1)) {
      const auto word = [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
      };
      if ((p == 0 || !word(header[p - 1])) && !word(header[p + name.size()])) return true;
    }
    return false;
  };
  auto check = [&](const auto& table) {
    for (const auto& f : table.fields()) EXPECT_TRUE(named(f->info().name)) << f->info().name;
  };
  check(ScenarioFile::table());
  check(PlantDeviations::table());
  check(InsParams::table());
  check(LinkImpairments::table());
}

TEST(Scenario, ActuationDelayIsAFieldAndOffByDefault) {
  const Scenario none = make_scenario(jsonconf::parse("{}", "s"), "s", robot());
  EXPECT_EQ(none.actuation_delay_ms, 0.0);
  EXPECT_FALSE(none.to_json().contains("actuation_delay_ms"));
  const Scenario d =
      make_scenario(jsonconf::parse(R"({"actuation_delay_ms": 10})", "s"), "s", robot());
  EXPECT_EQ(d.actuation_delay_ms, 10.0);
  EXPECT_EQ(d.to_json()["actuation_delay_ms"], 10.0);
  EXPECT_THAT(
      [] { make_scenario(jsonconf::parse(R"({"actuation_delay_ms": 2000})", "s"), "s", robot()); },
      ::testing::ThrowsMessage<ConfigError>(
          HasSubstr("s: actuation_delay_ms = 2000 is out of range [0, 1000] ms")));
}

TEST(Scenario, ControlPeriodOverridesTheRobotsForEmulatedRuns) {
  // Absent: the robot's (robot.json: 10 ms, telemetry 20 ms) and nothing in the header.
  const RobotConfig r = robot();
  const Scenario none = make_scenario(jsonconf::parse("{}", "s"), "s", r);
  EXPECT_FALSE(none.control_period_ms);
  EXPECT_FALSE(none.to_json().contains("control_period_ms"));
  EXPECT_EQ(robot_for(none, r).control_period_ms, 10u);
  EXPECT_EQ(robot_for(none, r).telemetry_period_ms, 20u);
  // 20 ms: the telemetry stays at 20 ms; 40 ms: it is raised to 40 ms (never faster than control).
  const Scenario s20 = make_scenario(jsonconf::parse(R"({"control_period_ms": 20})", "s"), "s", r);
  EXPECT_EQ(s20.to_json()["control_period_ms"], 20);
  EXPECT_EQ(robot_for(s20, r).control_period_ms, 20u);
  EXPECT_EQ(robot_for(s20, r).telemetry_period_ms, 20u);
  const Scenario s40 = make_scenario(jsonconf::parse(R"({"control_period_ms": 40})", "s"), "s", r);
  EXPECT_EQ(robot_for(s40, r).control_period_ms, 40u);
  EXPECT_EQ(robot_for(s40, r).telemetry_period_ms, 40u);
  EXPECT_EQ(to_wire(robot_for(s40, r)).control_period_ms, 40u);
  // Bounds 5..50 ms, integers, no distribution.
  EXPECT_EQ(error_of(R"({"control_period_ms": 4})"),
            "pop: control_period_ms = 4 is out of range [5, 50] ms (the robot's control period, "
            "sent in SET_PARAMS (default: the robot's))");
  EXPECT_EQ(error_of(R"({"control_period_ms": 60})"),
            "pop: control_period_ms = 60 is out of range [5, 50] ms (the robot's control period, "
            "sent in SET_PARAMS (default: the robot's))");
  EXPECT_THAT(error_of(R"({"control_period_ms": 12.5})"), HasSubstr("is not an integer"));
  EXPECT_EQ(error_of(R"({"control_period_ms": {"uniform": [10, 20]}})"),
            "pop: control_period_ms: distributions are allowed in plant, ins, uplink, downlink "
            "and actuation_delay_ms, not here");
}

TEST(Scenario, ControllerStateIsTheEstimateUnlessTruthIsAsked) {
  // Absent: the estimate, and nothing in the header (run logs of before keep their bytes).
  const Scenario none = make_scenario(jsonconf::parse("{}", "s"), "s", robot());
  EXPECT_EQ(none.controller_state, ControllerState::kEstimate);
  EXPECT_FALSE(none.to_json().contains("controller_state"));
  const Scenario est =
      make_scenario(jsonconf::parse(R"({"controller_state": "estimate"})", "s"), "s", robot());
  EXPECT_EQ(est.controller_state, ControllerState::kEstimate);
  const Scenario truth =
      make_scenario(jsonconf::parse(R"({"controller_state": "truth"})", "s"), "s", robot());
  EXPECT_EQ(truth.controller_state, ControllerState::kTruth);
  EXPECT_EQ(truth.to_json()["controller_state"], "truth");  // a truth-fed log says so
  // A misspelt value, another case, another type: each named, with what is allowed.
  EXPECT_THAT(error_of(R"({"controller_state": "truht"})"),
              HasSubstr("pop: controller_state = \"truht\" is not one of: estimate, truth"));
  EXPECT_THAT(error_of(R"({"controller_state": "Truth"})"),
              HasSubstr("pop: controller_state = \"Truth\" is not one of: estimate, truth"));
  EXPECT_THAT(error_of(R"({"controller_state": 1})"), HasSubstr("pop: controller_state"));
  EXPECT_THAT(error_of(R"({"controller_sate": "truth"})"),
              HasSubstr("unknown field controller_sate; did you mean controller_state?"));
}

TEST(Scenario, ScenariosWithoutTheNewFieldsWriteTheSameHeader) {
  // The run-log header holds Scenario::to_json(): absent effects stay absent.
  const Scenario s = load_scenario(config_path("scenarios/reference.json"), "reference", robot());
  const nlohmann::json j = s.to_json();
  EXPECT_EQ(j["plant"].size(), 13u) << j["plant"].dump();
  EXPECT_FALSE(j.contains("actuation_delay_ms"));
  EXPECT_EQ(s.plant.model_kind(), PlantModelKind::kRigid);
}

TEST(Population, TheShippedPopulationLoadsAndDrawsWithinItsBounds) {
  const Population pop =
      Population::load(config_path("scenarios/population.json"), "population", robot());
  ASSERT_EQ(pop.distributions().size(), 13u);  // 10 plant, 1 ins, 2 links
  std::map<std::string, std::vector<double>> values;
  for (std::uint64_t k = 0; k < 1000; ++k) {
    const nlohmann::json j = pop.draw_json(k);
    for (const FieldDistribution& d : pop.distributions()) {
      const double v =
          d.section.empty() ? j[d.field].get<double>() : j[d.section][d.field].get<double>();
      ASSERT_GE(v, d.lo) << d.path() << " draw " << k;
      ASSERT_LE(v, d.hi) << d.path() << " draw " << k;
      values[d.path()].push_back(v);
    }
  }
  auto mean = [](const std::vector<double>& x) {
    double s = 0;
    for (const double v : x) s += v;
    return s / static_cast<double>(x.size());
  };
  auto sd = [&](const std::vector<double>& x) {
    const double m = mean(x);
    double s = 0;
    for (const double v : x) s += (v - m) * (v - m);
    return std::sqrt(s / static_cast<double>(x.size() - 1));
  };
  // Uniform [0.75, 1.25]: mean 1, sd 0.5 / sqrt(12) = 0.1443 (sd of the mean 0.0046).
  EXPECT_NEAR(mean(values["plant.inertia_scale"]), 1.0, 0.015);
  EXPECT_NEAR(sd(values["plant.inertia_scale"]), 0.1443, 0.008);
  // N(1, 0.075^2) truncated at +-2 sigma: mean 1, sd 0.075 sqrt(1 - 2 * 2 phi(2) / (2 Phi(2) - 1))
  // = 0.075 * sqrt(1 - 4 * 0.053991 / 0.954500) = 0.065973 (sd of the mean 0.0021).
  EXPECT_NEAR(mean(values["plant.mass_scale"]), 1.0, 0.007);
  EXPECT_NEAR(sd(values["plant.mass_scale"]), 0.065973, 0.004);
  // Left and right wheels and up- and downlink are drawn on their own.
  EXPECT_NE(values["plant.left_wheel_radius_scale"], values["plant.right_wheel_radius_scale"]);
  EXPECT_NE(values["uplink.latency_ms"], values["downlink.latency_ms"]);
  // Every draw is a valid scenario (the cross-field rules hold), with a seed of its own.
  std::set<std::uint64_t> seeds;
  for (std::uint64_t k = 0; k < 50; ++k) {
    const Scenario s = pop.draw(k);
    EXPECT_EQ(s.name, "population");
    EXPECT_EQ(s.plant.model_kind(), PlantModelKind::kReduced);  // unequal wheels
    seeds.insert(s.seed);
  }
  EXPECT_EQ(seeds.size(), 50u);
}

TEST(Population, DrawKIsTheSameInAnyOrderAndOnAnyThread) {
  const Population a =
      Population::load(config_path("scenarios/population.json"), "population", robot());
  const Population b =
      Population::load(config_path("scenarios/population.json"), "population", robot());
  std::vector<nlohmann::json> forward, threaded(64);
  for (std::uint64_t k = 0; k < 64; ++k) forward.push_back(a.draw_json(k));
  for (std::uint64_t k = 64; k-- > 0;) EXPECT_EQ(b.draw_json(k), forward[k]) << "draw " << k;
  std::vector<std::thread> pool;
  for (int t = 0; t < 4; ++t) {
    pool.emplace_back([&, t] {
      for (std::uint64_t k = static_cast<std::uint64_t>(t); k < 64; k += 4)
        threaded[k] = a.draw_json(k);
    });
  }
  for (auto& th : pool) th.join();
  EXPECT_EQ(threaded, forward);
  EXPECT_EQ(a.draw(17).to_json(), b.draw(17).to_json());
  // Another base seed, other robots.
  nlohmann::json other = jsonconf::load_file(config_path("scenarios/population.json"));
  other["seed"] = 2028;
  const Population c = Population::from_json(other, "population", robot());
  EXPECT_NE(c.draw_json(0)["plant"], forward[0]["plant"]);
}

TEST(Population, SeedsAreWellMixed) {
  // seed_k = splitmix64(seed ^ splitmix64(k)): distinct for 1e5 draws, and neighbouring draws
  // differ in about half of their 64 bits (mean 32, sd 4 per pair: the mean of 1e4 pairs within
  // 0.2 of 32).
  std::set<std::uint64_t> seen;
  double bits = 0;
  for (std::uint64_t k = 0; k < 100000; ++k) {
    seen.insert(mix_seed(1, k));
    if (k < 10000) bits += std::popcount(mix_seed(1, k) ^ mix_seed(1, k + 1));
  }
  EXPECT_EQ(seen.size(), 100000u);
  EXPECT_NEAR(bits / 10000, 32.0, 0.2);
  EXPECT_NE(mix_seed(1, 0), mix_seed(2, 0));
  EXPECT_EQ(splitmix64(0), 0xE220A8397B1DCDAFull);  // the reference finaliser's first output
}

TEST(Population, ADistributionAddedElsewhereLeavesAFieldsDrawsAlone) {
  const auto one = Population::from_json(
      jsonconf::parse(R"({"plant": {"mass_scale": {"uniform": [0.9, 1.1]}}})", "p"), "p", robot());
  const auto two =
      Population::from_json(jsonconf::parse(R"({"plant": {"mass_scale": {"uniform": [0.9, 1.1]},
                                    "inertia_scale": {"uniform": [0.8, 1.2]}},
                          "ins": {"yaw_rate_bias_radps": {"uniform": [-0.02, 0.02]}}})",
                                            "p"),
                            "p", robot());
  for (std::uint64_t k = 0; k < 20; ++k) {
    EXPECT_EQ(one.draw_json(k)["plant"]["mass_scale"], two.draw_json(k)["plant"]["mass_scale"]);
  }
}

TEST(Population, SingleRunsUseDrawZero) {
  const Scenario single =
      load_scenario(config_path("scenarios/population.json"), "population", robot());
  const Population pop =
      Population::load(config_path("scenarios/population.json"), "population", robot());
  EXPECT_EQ(single.to_json(), pop.draw(0).to_json());
  EXPECT_THAT(single.file.description, HasSubstr("(draw 0 of population population (seed 2027))"));
  EXPECT_EQ(single.seed, pop.draw_seed(0));
  // A drawn scenario is concrete: the header it writes builds the very same scenario again.
  nlohmann::json header = pop.draw(7).to_json();
  header.erase("name");
  const Scenario again = make_scenario(header, "population", robot());
  EXPECT_EQ(again.to_json(), pop.draw(7).to_json());
  EXPECT_EQ(again.plant.mass_kg, pop.draw(7).plant.mass_kg);
  EXPECT_EQ(again.uplink.latency_ms, pop.draw(7).uplink.latency_ms);
}

TEST(Population, TruncatedNormalQuantiles) {
  FieldDistribution d;
  d.kind = FieldDistribution::Kind::kNormal;
  d.mean = 1;
  d.stddev = 0.1;
  d.lo = -9;
  d.hi = 11;  // +-100 sigma: untruncated to double precision
  EXPECT_NEAR(d.quantile(0.5), 1.0, 1e-12);
  EXPECT_NEAR(d.quantile(0.841344746), 1.1, 1e-7);  // Phi(1)
  EXPECT_NEAR(d.quantile(0.022750132), 0.8, 1e-7);  // Phi(-2)
  // +-5 sigma: the window's own CDF. P(X < 0.8 | window) = (Phi(-2) - Phi(-5)) / (1 - 2 Phi(-5))
  // = (0.0227501320 - 2.866516e-7) / (1 - 5.733031e-7) = 0.0227498584.
  d.lo = 0.5;
  d.hi = 1.5;
  EXPECT_NEAR(d.quantile(0.0227498584), 0.8, 1e-7);
  EXPECT_NEAR(d.quantile(0.0), 0.5, 1e-12);
  // A window far above the mean (mirrored internally to keep the CDF accurate): [mean + 4 sd,
  // mean + 6 sd] is dominated by its lower end. P(X < m + 4.5 sd | window) =
  // (Q(4) - Q(4.5)) / (Q(4) - Q(6)) = (3.1671e-5 - 3.3977e-6) / (3.1671e-5 - 9.8659e-10) = 0.89275.
  d.lo = 1.4;
  d.hi = 1.6;
  EXPECT_NEAR(d.quantile(0.89275), 1.45, 1e-4);
  EXPECT_GE(d.quantile(0.0), 1.4);
  EXPECT_LE(d.quantile(0.999999), 1.6);
  FieldDistribution u;
  u.lo = 2;
  u.hi = 4;
  EXPECT_EQ(u.quantile(0.25), 2.5);
}

TEST(Population, BadDistributionsAreRefusedWithNamedErrors) {
  EXPECT_EQ(error_of(R"({"plant": {"mass_scale": {"uniform": [0.05, 1.2]}}})"),
            "pop: plant.mass_scale: distribution bound 0.05 is outside the field's range "
            "[0.1, 10] (plant mass / model mass)");
  EXPECT_EQ(error_of(R"({"plant": {"mass_scale": {"uniform": [1.2, 0.9]}}})"),
            "pop: plant.mass_scale: uniform [1.2, 0.9] has lo > hi");
  EXPECT_EQ(error_of(R"({"plant": {"mass_scale": {"uniform": [1.2]}}})"),
            "pop: plant.mass_scale: uniform needs [lo, hi], two finite numbers, got [1.2]");
  EXPECT_EQ(
      error_of(
          R"({"ins": {"yaw_rate_bias_radps": {"normal": {"mean": 0, "std": 0, "min": -0.1, "max": 0.1}}}})"),
      "pop: ins.yaw_rate_bias_radps: normal std = 0 must be > 0");
  EXPECT_EQ(
      error_of(
          R"({"ins": {"yaw_rate_bias_radps": {"normal": {"mean": 0, "std": 0.01, "min": -0.1}}}})"),
      "pop: ins.yaw_rate_bias_radps: normal distribution needs \"max\"");
  EXPECT_EQ(
      error_of(R"({"ins": {"yaw_rate_bias_radps": {"normal": {"mean": 0, "sigma": 0.01}}}})"),
      "pop: ins.yaw_rate_bias_radps: normal: unknown key \"sigma\" (expected mean, std, min, max)");
  EXPECT_EQ(
      error_of(
          R"({"ins": {"yaw_rate_bias_radps": {"normal": {"mean": 0, "std": 0.01, "min": 0.1, "max": 0.1}}}})"),
      "pop: ins.yaw_rate_bias_radps: normal min = 0.1 must be below max = 0.1");
  EXPECT_EQ(
      error_of(
          R"({"plant": {"mass_scale": {"normal": {"mean": 0, "std": 0.001, "min": 0.5, "max": 1}}}})"),
      "pop: plant.mass_scale: normal window [0.5, 1] holds only 0 of N(0, 0.001^2): move the "
      "mean or widen std");
  EXPECT_EQ(error_of(R"({"uplink": {"baud": {"uniform": [9600, 115200]}}})"),
            "pop: uplink.baud: a distribution, but this field takes an integer in [0, 4000000] "
            "bit/s (only number fields can be drawn)");
  EXPECT_EQ(error_of(R"({"seed": {"uniform": [1, 2]}})"),
            "pop: seed: distributions are allowed in plant, ins, uplink, downlink and "
            "actuation_delay_ms, not here");
  EXPECT_THAT(error_of(R"({"plant": {"mass_scale": {"gauss": [1, 0.1]}}})"),
              HasSubstr("pop: plant.mass_scale: expected a number or a distribution {\"uniform\": "
                        "[lo, hi]} or {\"normal\": "));
  EXPECT_EQ(error_of(R"({"actuation_delay_ms": {"uniform": [-1, 10]}})"),
            "pop: actuation_delay_ms: distribution bound -1 is outside the field's range [0, 1000] "
            "ms (latency from the firmware's motor command to the plant (default: none))");
  // Unknown fields are still named by the table (on draw 0).
  EXPECT_THAT(error_of(R"({"plant": {"mass_scal": {"uniform": [0.9, 1.1]}}})"),
              HasSubstr("unknown field plant.mass_scal; did you mean mass_scale?"));
  // A cross-field rule broken by the values drawn names the draw.
  const std::string rule = error_of(
      R"({"plant": {"coulomb_friction_nm": 0.05, "stiction_torque_nm": {"uniform": [0.01, 0.03]}}})");
  EXPECT_THAT(rule, HasSubstr("pop (draw 0): plant: stiction_torque_nm = "));
  EXPECT_THAT(rule, HasSubstr("N m is below coulomb_friction_nm = 0.05 N m"));
}

}  // namespace
}  // namespace ground::emu
