// `ground tune` as a real process: from deliberately poor H2 weights a tiny budget improves the
// objective, the file it writes loads and `ground gains` prints its provenance; the same seed
// gives the same bytes with --jobs 1 and 2; bad arguments each get a named error, exit 2, and
// nothing written.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "itest.hpp"

namespace ground::itest {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

std::string fmt_mm(double m) {
  char b[64];
  std::snprintf(b, sizeof b, "%.4g mm", m * 1e3);
  return b;
}

RunOutput ground(const std::string& dir, std::vector<std::string> args) {
  args.insert(args.begin(), kGround);
  return run(args, dir + "/out.txt", dir + "/err.txt", 120s);
}

// The paper-style soft weights (README "ground tune"): alpha2 = 0.35, g211 = 6, G222 = 12 I. The
// s-loop is slow (alpha2^2 m_eff ~ 0.27 s) and the stiffness Phi / (alpha2^2 eta) = 0.35 * 12 /
// (0.35^2 * 0.35 * 6) ~ 16 N/m: centimetres of error on the reference robot.
const char* kPoor = R"({"controller": "h2",
  "h2": {"alpha2": 0.35, "g211": 6, "G222": [[12, 0], [0, 12]], "G212": [[0, 0], [0, 0]]},
  "kanayama": {"kx": 4, "ky": 100, "ktheta": 20}, "pi": {"kp": 0.5, "ki": 7},
  "h2i": {"ki": 10, "fmax": 5}})";

// A budget of 8 on the circle alone: 9 evaluations of 1 run each (~0.2 s a run).
std::vector<std::string> tune_args(const std::string& dir, const std::string& out,
                                   const std::string& jobs) {
  return {"tune",
          "--controller",
          "h2",
          "--start",
          dir + "/poor.json",
          "--budget",
          "8",
          "--traj",
          "circle",
          "--jobs",
          jobs,
          "-o",
          out,
          "--json"};
}

TEST(Tune, ImprovesPoorGainsWritesProvenanceAndIsTheSameWhateverTheJobs) {
  const std::string dir = test_dir();
  write_file(dir + "/poor.json", kPoor);
  // The provenance's date from SOURCE_DATE_EPOCH: the file is then a function of the inputs.
  ::setenv("SOURCE_DATE_EPOCH", "1800000000", 1);  // 2027-01-15T08:00:00Z
  const RunOutput one = ground(dir, tune_args(dir, dir + "/g1.json", "1"));
  ASSERT_FALSE(one.timed_out);
  ASSERT_EQ(one.status.code, 0) << one.err;
  const RunOutput two = ground(dir, tune_args(dir, dir + "/g2.json", "2"));
  ::unsetenv("SOURCE_DATE_EPOCH");
  ASSERT_EQ(two.status.code, 0) << two.err;

  const std::string g1 = slurp(dir + "/g1.json"), g2 = slurp(dir + "/g2.json");
  ASSERT_FALSE(g1.empty());
  EXPECT_EQ(g1, g2) << "--jobs 1 and --jobs 2 wrote different gains files";

  const nlohmann::json j1 = nlohmann::json::parse(one.out), j2 = nlohmann::json::parse(two.out);
  EXPECT_EQ(j1.at("trace"), j2.at("trace")) << "the searches differ with --jobs";
  EXPECT_EQ(j1.at("ground_tune"), 1);
  EXPECT_EQ(j1.at("controller"), "h2");
  EXPECT_EQ(j1.at("scenario"), "reference");
  EXPECT_EQ(j1.at("seed"), 7);  // config/scenarios/reference.json's
  EXPECT_EQ(j1.at("objective"), "rms");
  // The start is evaluated first (index 0), then at most the budget's 8 calls.
  const auto& trace = j1.at("trace");
  ASSERT_GE(trace.size(), 2u);
  EXPECT_LE(trace.size(), 9u);
  EXPECT_EQ(trace[0].at("index"), 0);
  EXPECT_EQ(trace[0].at("gains").at("alpha2"), 0.35);
  const double start = j1.at("start").at("figure"), best = j1.at("best").at("figure");
  EXPECT_TRUE(j1.at("start").at("feasible").get<bool>()) << j1.at("start").dump();
  EXPECT_TRUE(j1.at("best").at("feasible").get<bool>());
  // Centimetres at the start (true RMS on the reference circle), and the search improves on it.
  EXPECT_GT(start, 0.01) << "the poor weights are not poor";
  EXPECT_LT(best, start) << "the search did not improve the objective";
  // The best is the minimum of the feasible trace.
  double min_feasible = HUGE_VAL;
  for (const auto& e : trace)
    if (e.at("feasible").get<bool>())
      min_feasible = std::min(min_feasible, e.at("figure").get<double>());
  EXPECT_EQ(best, min_feasible);

  // The written file: the tuned weights and the provenance, which the loader accepts...
  const nlohmann::json g = nlohmann::json::parse(g1);
  EXPECT_EQ(g.at("h2").at("alpha2"), j1.at("best").at("gains").at("alpha2"));
  EXPECT_EQ(g.at("kanayama"), nlohmann::json::parse(kPoor).at("kanayama"));  // kept
  const auto& p = g.at("provenance");
  EXPECT_EQ(p.at("tool"), "ground tune");
  EXPECT_EQ(p.at("date"), "2027-01-15T08:00:00Z");
  EXPECT_EQ(p.at("scenario"), "reference");
  EXPECT_EQ(p.at("seed"), 7);
  EXPECT_EQ(p.at("objective"), "rms");
  EXPECT_EQ(p.at("figure"), best);
  EXPECT_EQ(p.at("start_figure"), start);
  EXPECT_EQ(p.at("evaluations"), trace.size());
  EXPECT_EQ(p.at("trajectories"), nlohmann::json({"circle"}));
  EXPECT_THAT(p.at("version").get<std::string>(), StartsWith("ground "));
  // ... and `ground gains` prints.
  const RunOutput shown = ground(dir, {"gains", dir + "/g1.json"});
  EXPECT_EQ(shown.status.code, 0) << shown.out << shown.err;
  EXPECT_THAT(shown.out, HasSubstr("provenance: ground tune"));
  EXPECT_THAT(shown.out, HasSubstr("2027-01-15T08:00:00Z"));
  EXPECT_THAT(shown.out, HasSubstr("scenario reference (seed 7, 1 draw), circle"));
  EXPECT_THAT(shown.out, HasSubstr(fmt_mm(best)));
  const RunOutput shown_json = ground(dir, {"gains", dir + "/g1.json", "--json"});
  EXPECT_EQ(nlohmann::json::parse(shown_json.out).at("provenance"), p);
}

// The discrete-time loop check is a constraint: on all_effects (2 ms of actuation delay) the
// default h2i gains fail it (line and circle "nearly unstable", max |lambda| 0.9906 / 0.991 >=
// 0.99), yet they are the best point a budget of 1 reaches. Without the check that point is
// written (and `ground gains` at 2 ms of delay fails it, exit 1); with it nothing is written
// (exit 1). With a budget of 8 the written point is one that passes: `ground gains` exit 0.
TEST(Tune, APointThatFailsTheLoopCheckIsNeverWritten) {
  // The start: the default gains with alpha2 0.06 (stiffer than the default's 0.08), which fail
  // the check at all_effects' 2 ms of delay on the circle (0.9946, nearly unstable). (The default
  // gains themselves did, 0.9906 on the line, until issue 12's velocity observers: now 0.9813.)
  const std::string dir = test_dir();
  const std::string gains = dir + "/stiff.json";
  write_file(gains, R"({"controller": "h2i",
    "h2": {"alpha2": 0.06, "g211": 1.0, "G222": [[24.0, 0.0], [0.0, 24.0]],
           "G212": [[0.0, 0.0], [0.0, 0.0]]},
    "kanayama": {"kx": 4.0, "ky": 100.0, "ktheta": 20.0}, "pi": {"kp": 0.5, "ki": 7.0},
    "h2i": {"ki": 10.0, "fmax": 5.0}})");
  auto tune = [&](const std::string& out, const std::string& budget, bool check) {
    std::vector<std::string> a{
        "tune",   "--controller", "h2i",  "--start", gains, "--scenario", "all_effects", "--traj",
        "circle", "--budget",     budget, "--jobs",  "2",   "-o",         out,           "--json"};
    if (!check) a.push_back("--no-loop-check");
    return ground(dir, a);
  };
  auto gains_at_2ms = [&](const std::string& file) {
    return ground(dir, {"gains", file, "--actuation-delay-ms", "2"});
  };
  // Unconstrained: the start is written, and it fails the check.
  const RunOutput free1 = tune(dir + "/free1.json", "1", false);
  ASSERT_EQ(free1.status.code, 0) << free1.err;
  EXPECT_TRUE(nlohmann::json::parse(free1.out).at("loop_check").is_null());
  const RunOutput free_gains = gains_at_2ms(dir + "/free1.json");
  EXPECT_EQ(free_gains.status.code, 1) << free_gains.out;
  EXPECT_THAT(free_gains.out, HasSubstr("nearly unstable"));
  // Constrained: the same search finds nothing feasible and writes nothing.
  const RunOutput con1 = tune(dir + "/con1.json", "1", true);
  EXPECT_EQ(con1.status.code, 1) << con1.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/con1.json"));
  EXPECT_THAT(con1.err, HasSubstr("no feasible gains found"));
  const nlohmann::json j1 = nlohmann::json::parse(con1.out);
  EXPECT_FALSE(j1.at("start").at("feasible").get<bool>());
  EXPECT_THAT(j1.at("start").at("reason").get<std::string>(),
              StartsWith("discrete-time loop check: circle: nearly unstable (max |lambda| 0.99"));
  EXPECT_EQ(j1.at("loop_check").at("actuation_delay_ms"), 2.0);  // the scenario's
  EXPECT_TRUE(j1.at("output").is_null());
  // A budget of 8: what is written passes the check; every point that failed it was simulated
  // (its penalised figure guides the search) but is not the best.
  const RunOutput con8 = tune(dir + "/con8.json", "8", true);
  ASSERT_EQ(con8.status.code, 0) << con8.err;
  const nlohmann::json j8 = nlohmann::json::parse(con8.out);
  const RunOutput ok = gains_at_2ms(dir + "/con8.json");
  EXPECT_EQ(ok.status.code, 0) << ok.out;
  EXPECT_THAT(ok.out, HasSubstr("result: all checks pass"));
  EXPECT_TRUE(j8.at("best").at("feasible").get<bool>());
  EXPECT_LT(j8.at("best").at("loop_max_abs_lambda").get<double>(), 0.99);
  int failed = 0;
  for (const auto& e : j8.at("trace")) {
    const std::string why = e.at("reason");
    if (why.find("discrete-time loop check") == std::string::npos) continue;
    ++failed;
    EXPECT_FALSE(e.at("feasible").get<bool>()) << e.dump();
    EXPECT_NE(e.at("index"), j8.at("best").at("index"));
  }
  EXPECT_GT(failed, 0);
  EXPECT_EQ(j8.at("loop_check").at("failed"), failed);
}

TEST(Tune, BadArgumentsAreNamedExit2AndWriteNothing) {
  const std::string dir = test_dir();
  write_file(dir + "/poor.json", kPoor);
  std::filesystem::create_directory(dir + "/adir");
  const std::string out = dir + "/never.json";
  const std::vector<std::string> base{"tune", "--start", dir + "/poor.json", "--traj", "circle"};
  auto with = [&](std::vector<std::string> extra, bool add_o = true, bool add_start = true) {
    std::vector<std::string> a = base;
    if (!add_start) a.erase(a.begin() + 1, a.begin() + 3);
    a.insert(a.end(), extra.begin(), extra.end());
    if (add_o) a.insert(a.end(), {"-o", out});
    return a;
  };
  struct Case {
    std::vector<std::string> args;
    std::string err;
  };
  const std::vector<Case> cases = {
      {with({"--controller", "lqr"}), "--controller"},
      {with({"--controller", "h2", "--budget", "0"}), "--budget"},
      {with({"--controller", "h2", "--budget", "nan"}), "--budget: \"nan\" is not a number"},
      {with({"--controller", "h2", "--scenario", dir + "/missing.json"}), "missing.json"},
      {with({"--controller", "h2", "--scenario", dir + "/poor.json"}), "poor.json"},
      {with({"--controller", "h2", "-o", dir + "/adir"}, false), "adir"},
      {with({"--controller", "h2", "--draws", "3"}),
       "--draws 3: scenario reference is one robot (no distributions); only 1 draw"},
      {with({"--budget", "5"}), "--controller is required"},
      {with({"--controller", "h2"}, false), "--output is required"},
      {with({"--controller", "h2", "--start", dir + "/missing.json"}, true, false), "missing.json"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(testing::PrintToString(c.args));
    const RunOutput r = ground(dir, c.args);
    ASSERT_FALSE(r.timed_out);
    EXPECT_EQ(r.status.code, 2) << r.err;
    EXPECT_THAT(r.err, HasSubstr(c.err));
    EXPECT_THAT(r.err, StartsWith("ground: "));
    EXPECT_EQ(r.out, "");
    EXPECT_FALSE(std::filesystem::exists(out));
  }
  // Nothing left in the directory but what the test put there (no temporary of -o).
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    EXPECT_TRUE(name == "poor.json" || name == "adir" || name == "out.txt" || name == "err.txt")
        << name;
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir + "/adir"));
}

}  // namespace
}  // namespace ground::itest
