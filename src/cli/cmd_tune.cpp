// ground tune --controller h2|h2i|kanayama_pi -o FILE: the controller's gains searched on the
// emulator (tune.hpp: the space, the objective, the constraints, the optimiser), starting from
// --start (default gains.json of the config search), on --scenario (default reference: its one
// robot; a population: --draws of its robots), on the circle and the square. Writes the start's
// file with the best gains and a "provenance" object (config.hpp GainsProvenance); prints the
// start and the best point (or, with --json, them and every evaluation as JSON). Every point
// must pass the discrete-time loop check (loop_check.hpp) at the robot's control period and the
// scenario's largest actuation delay, as `ground tx --emulate` checks it, unless --no-loop-check.
//
// Exit 0 when gains were written, 1 when no feasible point was found (nothing written), 2 for a
// bad command line or configuration (nothing run, nothing written).
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <optional>
#include <thread>

#include "bench_run.hpp"
#include "build_info.hpp"
#include "command.hpp"
#include "ground/config.hpp"
#include "ground/diag.hpp"
#include "ground/emu/scenario.hpp"
#include "ground/error.hpp"
#include "ground/jsonconf.hpp"
#include "ground/version.hpp"
#include "loop_check.hpp"
#include "options.hpp"
#include "output_file.hpp"
#include "progress.hpp"
#include "resolve.hpp"
#include "tune.hpp"

namespace ground::cli {
namespace {

struct TuneArgs {
  std::string controller;
  RobotArgs robot;  // --robot
  std::string start;
  EmulatorArgs emu;  // --scenario, --seed
  std::string objective = "rms";
  std::string algorithm = "bobyqa";
  std::uint64_t budget = 60;
  unsigned jobs = 1;
  std::optional<std::uint64_t> draws;
  std::vector<std::string> trajs{"circle", "square"};
  std::string out;
  OutputArgs output;
  BenchSettings settings;
  double saturation_max_pct = 5.0;
  LoopArgs loop;  // --no-loop-check
};

// A population's default number of draws.
constexpr std::uint64_t kDefaultDraws = 4;

Controller controller_of(const std::string& name) {
  return name == "h2"    ? Controller::kH2
         : name == "h2i" ? Controller::kH2i
                         : Controller::kKanayamaPi;
}

// The provenance date: $SOURCE_DATE_EPOCH when set (reproducible output,
// https://reproducible-builds.org/specs/source-date-epoch/), else now; UTC.
std::string provenance_date() {
  std::time_t t = std::time(nullptr);
  if (const char* e = std::getenv("SOURCE_DATE_EPOCH"); e && *e) {
    const std::optional<std::uint64_t> v = jsonconf::parse_unsigned(e);
    if (!v || *v > 253402300799ULL)  // 9999-12-31T23:59:59Z
      throw Exit(
          kExitUsage,
          fmt::format("SOURCE_DATE_EPOCH=\"{}\": not seconds since 1970 (0..253402300799)", e));
    t = static_cast<std::time_t>(*v);
  }
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// The figure in the objective's display unit: mm for rms and p95, J as it is.
double shown(TuneObjective o, double v) {
  return o == TuneObjective::kJ ? v : v * 1e3;
}
const char* shown_unit(TuneObjective o) {
  return o == TuneObjective::kJ ? "" : " mm";
}

nlohmann::json eval_json(const TuneResult& r, const TuneEval& e,
                         const std::vector<std::string>& t) {
  nlohmann::json gains = nlohmann::json::object();
  for (std::size_t i = 0; i < r.params.size(); ++i) gains[r.params[i].name] = e.values[i];
  nlohmann::json j{{"index", e.index},       {"gains", gains},     {"figure", e.figure},
                   {"feasible", e.feasible}, {"reason", e.reason}, {"simulated", e.simulated}};
  if (e.loop_checked) j["loop_max_abs_lambda"] = e.loop_radius;
  if (e.simulated) {
    nlohmann::json per = nlohmann::json::object();
    for (std::size_t k = 0; k < t.size(); ++k)
      per[t[k]] = {{"figure", e.traj_figures[k]}, {"rms_m", e.traj_rms_m[k]}};
    j["trajectories"] = per;
    j["saturated_max_pct"] = e.saturated_max_pct;
  }
  return j;
}

std::string eval_row(const TuneResult& r, const TuneEval& e, TuneObjective o, const char* label) {
  std::string s = fmt::format("{:<6}", label);
  for (double v : e.values) s += fmt::format(" {:>10.4g}", v);
  if (e.feasible) {
    s += fmt::format(" {:>10.4g}", shown(o, e.figure));
  } else {
    s += fmt::format(" {:>10}", "infeasible");
  }
  for (double v : e.traj_rms_m) s += fmt::format(" {:>10.3f}", v * 1e3);
  if (e.simulated) s += fmt::format(" {:>6.1f}", e.saturated_max_pct);
  if (!e.feasible) s += "  " + e.reason;
  (void)r;
  return s + "\n";
}

void run(const TuneArgs& a, Context& ctx) {
  const Controller c = controller_of(a.controller);
  const TuneObjective objective = a.objective == "p95" ? TuneObjective::kP95
                                  : a.objective == "J" ? TuneObjective::kJ
                                                       : TuneObjective::kRms;
  if (a.out == "-")
    throw Exit(kExitUsage, "-o -: give a file (the gains are written whole, at the end)");
  // Everything is loaded and checked, and the output file opened, before the first run.
  const std::string robot_path = find_config(a.robot.robot_file, "robot.json");
  const RobotConfig robot = RobotConfig::load(robot_path);
  const std::string start_path = find_config(a.start, "gains.json");
  const GainsConfig start = GainsConfig::load(start_path);
  const std::string scenario_file = scenario_path(a.emu.scenario);
  nlohmann::json file = jsonconf::load_file(scenario_file);
  if (a.emu.seed) file["seed"] = *a.emu.seed;
  const emu::Population pop = emu::Population::from_json(file, a.emu.scenario, robot);
  TuneOptions o;
  o.controller = c;
  o.objective = objective;
  o.algorithm = a.algorithm;
  o.budget = a.budget;
  o.jobs = a.jobs;
  o.seed = pop.seed();
  o.settings = a.settings;
  o.saturation_max_pct = a.saturation_max_pct;
  o.trajs = a.trajs;
  const std::uint64_t draws = a.draws.value_or(pop.has_distributions() ? kDefaultDraws : 1);
  if (!pop.has_distributions()) {
    if (draws != 1)
      throw Exit(kExitUsage,
                 fmt::format("--draws {}: scenario {} is one robot (no distributions); only 1 "
                             "draw",
                             draws, a.emu.scenario));
    o.draws.push_back(pop.concrete());
  } else {
    for (std::uint64_t k = 0; k < draws; ++k) o.draws.push_back(pop.draw(k));
  }
  if (!a.loop.skip) {
    // At the robot's control period and the scenario's largest actuation delay: what `ground tx
    // --emulate --scenario` checks before it runs.
    double delay_ms = 0;
    for (const emu::Scenario& d : o.draws) delay_ms = std::max(delay_ms, d.actuation_delay_ms);
    o.loop_check = loop_check_options(a.loop, robot, delay_ms);
  }
  const std::string date = provenance_date();
  StreamedOutputFile out(a.out, "-o");

  const bool bar = progress_wanted();
  o.on_eval = [&](const TuneEval& e, const TuneEval& best, double elapsed_s) {
    diag::debug("tune: evaluation {}: figure {:.6g}{}", e.index, e.figure,
                e.feasible ? "" : " (infeasible: " + e.reason + ")");
    if (bar) {
      draw_progress(std::min<std::uint64_t>(e.index, a.budget), a.budget, "evaluations",
                    best.feasible ? fmt::format("best {:.4g}{}", shown(objective, best.figure),
                                                shown_unit(objective))
                                  : std::string("no feasible point yet"),
                    elapsed_s);
    }
  };
  const TuneResult r = tune(robot, start, o);
  if (bar) end_progress();

  const std::uint64_t evaluations = r.trace.size();
  const std::string version = fmt::format("ground {} (commit {})", kVersion, kGitCommit);
  const std::size_t simulated = static_cast<std::size_t>(
      std::count_if(r.trace.begin(), r.trace.end(), [](const TuneEval& e) { return e.simulated; }));
  if (r.best.feasible) {
    GainsConfig g = r.best_gains;
    GainsProvenance p;
    p.tool = "ground tune";
    p.version = version;
    p.date = date;
    p.controller = controller_name(c);
    p.scenario = a.emu.scenario;
    p.seed = pop.seed();
    p.draws = draws;
    p.trajectories = o.trajs;
    p.objective = objective_name(objective);
    p.figure = r.best.figure;
    if (r.start.feasible) p.start_figure = r.start.figure;
    p.evaluations = evaluations;
    p.algorithm = a.algorithm;
    p.start = start_path;
    g.provenance = p;
    const std::string text = g.to_json().dump(2) + "\n";
    out.write({reinterpret_cast<const std::uint8_t*>(text.data()), text.size()});
    out.commit();
  }

  if (a.output.json) {
    nlohmann::json trace = nlohmann::json::array();
    for (const TuneEval& e : r.trace) trace.push_back(eval_json(r, e, o.trajs));
    nlohmann::json params = nlohmann::json::array();
    for (const TuneParam& p : r.params)
      params.push_back({{"name", p.name}, {"unit", p.unit}, {"lo", p.lo}, {"hi", p.hi}});
    const nlohmann::json j{
        {"ground_tune", 1},
        {"controller", controller_name(c)},
        {"scenario", a.emu.scenario},
        {"seed", pop.seed()},
        {"draws", draws},
        {"trajectories", o.trajs},
        {"objective", objective_name(objective)},
        {"combined", "mean over the trajectories"},
        {"algorithm", a.algorithm},
        {"budget", a.budget},
        {"jobs", a.jobs},
        {"params", params},
        {"start", eval_json(r, r.start, o.trajs)},
        {"best", eval_json(r, r.best, o.trajs)},
        {"evaluations", evaluations},
        {"simulated", simulated},
        {"calls", r.calls},
        {"stop", r.stop},
        {"wall_s", r.wall_s},
        {"loop_check",
         o.loop_check
             ? nlohmann::json{{"control_period_ms",
                               o.loop_check->control_period_ms.value_or(robot.control_period_ms)},
                              {"actuation_delay_ms", o.loop_check->actuation_delay_ms},
                              {"threshold", o.loop_check->threshold},
                              {"checked", r.loop_checks},
                              {"failed", r.loop_failures},
                              {"wall_s", r.loop_check_s}}
             : nlohmann::json()},
        {"output", r.best.feasible ? nlohmann::json(out.name()) : nlohmann::json()},
        {"trace", trace}};
    std::fputs((j.dump(1) + "\n").c_str(), stdout);
  } else {
    std::string s = fmt::format(
        "ground tune: {} from {} on {} (seed {}, {} draw{}) x {}; objective {} (mean over the "
        "trajectories{}), NLopt {}, budget {}\n",
        controller_name(c), start_path, a.emu.scenario, pop.seed(), draws, draws == 1 ? "" : "s",
        fmt::join(o.trajs, ", "), objective_name(objective),
        objective == TuneObjective::kJ ? "" : ", mm", a.algorithm, a.budget);
    s += fmt::format("{:<6}", "");
    for (const TuneParam& p : r.params) s += fmt::format(" {:>10}", p.name);
    s += fmt::format(" {:>10}", objective_name(objective));
    for (const std::string& t : o.trajs) s += fmt::format(" {:>10}", t + " mm");
    s += fmt::format(" {:>6}\n", "sat %");
    s += eval_row(r, r.start, objective, "start");
    s += eval_row(r, r.best, objective, "best");
    s += fmt::format(
        "{} evaluations ({} simulated, {} NLopt calls) in {:.1f} s wall with {} job{}; {}\n",
        evaluations, simulated, r.calls, r.wall_s, a.jobs, a.jobs == 1 ? "" : "s", r.stop);
    if (o.loop_check) {
      s += fmt::format(
          "discrete-time loop check (threshold {:g}, actuation delay {:g} ms): {} points checked, "
          "{} failed, {:.1f} s{}\n",
          o.loop_check->threshold, o.loop_check->actuation_delay_ms, r.loop_checks, r.loop_failures,
          r.loop_check_s,
          r.best.loop_checked ? fmt::format("; best's max |lambda| {:.4f}", r.best.loop_radius)
                              : std::string());
    } else {
      s += "discrete-time loop check: not run (--no-loop-check)\n";
    }
    if (r.best.feasible) {
      s += r.best.index == 0 ? fmt::format("no point beat the start; wrote it to {}\n", out.name())
                             : fmt::format("wrote {}\n", out.name());
    }
    std::fputs(s.c_str(), stdout);
  }
  if (!r.best.feasible) {
    diag::error("no feasible gains found in {} evaluations (the start: {}); nothing written",
                evaluations, r.start.reason);
    ctx.exit_code = kExitFailure;
    return;
  }
  ctx.exit_code = kExitOk;
}

void setup(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<TuneArgs>();
  CLI::App* cmd = app.add_subcommand(
      "tune",
      "Search a controller's gains on the emulator (NLopt) and write them with their provenance");
  CLI::App& what = section(*cmd, "Search");
  one_of(what.add_option("--controller", a->controller, "The controller whose gains to tune"),
         {"h2", "h2i", "kanayama_pi"})
      ->required();
  what.add_option("--start", a->start,
                  "Gains file to start from; the gains not searched are kept from it (default "
                  "gains.json of the config search)")
      ->check(path_check())
      ->type_name("FILE");
  one_of(what.add_option("--objective", a->objective,
                         "rms: mean true RMS error over the draws; p95: its 95th percentile over "
                         "the draws; J: the paper's cost; each the mean over circle and square")
             ->default_val("rms"),
         {"rms", "p95", "J"});
  one_of(what.add_option("--algorithm", a->algorithm,
                         "NLopt's derivative-free local algorithm (LN_BOBYQA or LN_SBPLX)")
             ->default_val("bobyqa"),
         {"bobyqa", "sbplx"});
  add_number_option(what, "--budget", a->budget, "Objective evaluations at most", "",
                    std::uint64_t{60}, std::uint64_t{1}, std::uint64_t{100000});
  add_number_option(what, "--jobs", a->jobs,
                    "Runs of one point in parallel (results are the same for any value)", "", 1u,
                    1u, 1024u);
  what.add_option("--draws", a->draws,
                  "Robots drawn from a population --scenario (default 4; a concrete scenario: 1)")
      ->check(number_check())
      ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{10000}));
  add_number_option(what, "--max-saturation", a->saturation_max_pct,
                    "A point whose runs saturate more of their control ticks is infeasible", "%",
                    5.0, 0.0, 20.0);
  one_of(what.add_option("--traj", a->trajs, "Trajectories (default circle square)"),
         {"circle", "square"})
      ->default_val(std::vector<std::string>{"circle", "square"});
  add_settle_option(what, a->settings.settle_s);
  add_loop_options(*cmd, a->loop, {.skip = true});
  add_robot_options(*cmd, a->robot, {});
  a->emu.scenario = "reference";
  add_emulator_options(*cmd, a->emu, {.seed = true, .truth_log = false});
  CLI::App& output = section(*cmd, "Output");
  output.add_option("-o,--output", a->out, "The tuned gains file (written whole at the end)")
      ->required()
      ->check(path_check())
      ->type_name("FILE");
  add_output_options(*cmd, a->output, {});
  cmd->footer(
      "Exit codes: 0 gains written, 1 no feasible gains found (nothing written), 2 usage or "
      "configuration error (nothing run or written).");
  cmd->callback([a, &ctx] { run(*a, ctx); });
}

GROUND_COMMAND("tune", setup);

}  // namespace
}  // namespace ground::cli
