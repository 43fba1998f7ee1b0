// ground bench: the H2 law and the Kanayama+PI baseline on the circle and the square, in the
// nominal and the reference scenario, in-process, as one table (DESIGN.md section 7).
//
// Each run is a whole `ground tx --emulate` session (handshake, upload, streaming, stop) in
// virtual time; errors are the emulator's TRUE error of the controlled point against the
// firmware's reference, after the settling time.
#include <fmt/core.h>

#include <chrono>

#include "command.hpp"
#include "ground/config.hpp"
#include "ground/emu/inprocess.hpp"
#include "ground/emu/scenario.hpp"
#include "ground/gains.hpp"
#include "ground/metrics.hpp"
#include "ground/session.hpp"
#include "ground/trajectory_spec.hpp"
#include "options.hpp"
#include "resolve.hpp"

namespace ground::cli {
namespace {

struct BenchArgs {
  RobotArgs robot;
  EmulatorArgs emu;  // emu.scenarios
  OutputArgs out;
  std::vector<std::string> trajs{"circle", "square"};
  double settle_s = 2.0;
  double threshold_m = 0.005;
};

struct Row {
  std::string scenario, traj, controller;
  Outcome outcome = Outcome::kPending;
  TrackingMetrics m;
  double peak_v = 0, sat_pct = 0, speedup = 0, virtual_s = 0;
};

Row run_one(const RobotConfig& robot, GainsConfig gains, Controller c, const emu::Scenario& sc,
            const std::string& traj_name, const BenchArgs& a) {
  gains.controller = c;
  TrajectorySpec spec;
  spec.kind = traj_name == "square" ? TrajectoryKind::kSquare : TrajectoryKind::kCircle;
  const Pose2 origin{};
  SessionConfig cfg;
  cfg.trajectory = make_trajectory(spec, &origin);
  // As `ground tx` does by default: the reference starts at the robot's controlled point.
  cfg.anchor_reference = [spec](const Pose2& c) -> std::shared_ptr<const Trajectory> {
    return make_trajectory(spec, &c);
  };
  cfg.params = to_wire(robot);
  cfg.gains = to_wire(gains);
  cfg.settle_s = a.settle_s;
  Session session(cfg);
  emu::EmuRobot bot(sc);
  emu::InProcessRun run(session, bot, sc);
  std::vector<TrackSample> samples;
  Row row;
  run.on_truth = [&](const emu::Truth& t) {
    if (!t.has_ref || session.phase() != Phase::kRunning || t.traj_time_s < 0) return;
    TrackSample s;
    s.t_s = t.traj_time_s;
    s.p = {t.cx, t.cy};
    s.p_ref = {t.ref_x, t.ref_y};
    samples.push_back(s);
    row.peak_v = std::max({row.peak_v, std::abs(t.volts_left), std::abs(t.volts_right)});
  };
  const auto res = run.run();
  const fw_stats* st = fw_get_stats(&bot.firmware());
  row.scenario = sc.name;
  row.traj = traj_name;
  row.controller = c == Controller::kH2 ? "H2" : "Kanayama+PI";
  row.outcome = session.outcome();
  row.m = tracking_metrics(samples, a.settle_s, a.threshold_m);
  row.sat_pct = st->control_ticks ? 100.0 * st->saturated_ticks / st->control_ticks : 0.0;
  row.speedup = res.speedup();
  row.virtual_s = res.virtual_s;
  return row;
}

void run_bench(const BenchArgs& a, Context& ctx) {
  const RobotSetup rs = load_robot_setup(a.robot);
  const std::string& robot_path = rs.robot_path;
  const std::string& gains_path = rs.gains_path;
  const RobotConfig& robot = rs.robot;
  const GainsConfig& gains = rs.gains;
  std::vector<emu::Scenario> scenarios;
  for (const auto& s : a.emu.scenarios) scenarios.push_back(resolve_scenario(s, robot));
  std::vector<Row> rows;
  double total_virtual = 0, total_wall = 0;
  const auto wall0 = std::chrono::steady_clock::now();
  for (const auto& sc : scenarios) {
    for (const auto& t : a.trajs) {
      for (Controller c : {Controller::kH2, Controller::kKanayamaPi}) {
        rows.push_back(run_one(robot, gains, c, sc, t, a));
        total_virtual += rows.back().virtual_s;
      }
    }
  }
  total_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  bool h2_ok = true;
  nlohmann::json out = nlohmann::json::array();
  if (!a.out.json) {
    fmt::print(
        "ground bench: {} and {}, settle {:g} s, convergence below {:g} mm; true error of the "
        "controlled point\n",
        robot_path, gains_path, a.settle_s, a.threshold_m * 1e3);
    fmt::print("{:<10} {:<7} {:<12} {:>9} {:>9} {:>8} {:>7} {:>6} {:>8}  {}\n", "scenario", "traj",
               "controller", "rms [mm]", "max [mm]", "conv [s]", "peak V", "sat %", "speed x",
               "outcome");
  }
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    if (!a.out.json) {
      fmt::print(
          "{:<10} {:<7} {:<12} {:>9.3f} {:>9.3f} {:>8} {:>7.2f} {:>6.1f} {:>8.0f}  {}\n",
          r.scenario, r.traj, r.controller, r.m.rms_m * 1e3, r.m.max_m * 1e3,
          r.m.convergence_s ? fmt::format("{:.2f}", *r.m.convergence_s) : std::string("never"),
          r.peak_v, r.sat_pct, r.speedup, outcome_name(r.outcome));
    }
    out.push_back({{"scenario", r.scenario},
                   {"traj", r.traj},
                   {"controller", r.controller},
                   {"rms_m", r.m.rms_m},
                   {"max_m", r.m.max_m},
                   {"convergence_s", r.m.convergence_s ? nlohmann::json(*r.m.convergence_s)
                                                       : nlohmann::json(nullptr)},
                   {"peak_volts", r.peak_v},
                   {"saturated_pct", r.sat_pct},
                   {"speedup", r.speedup},
                   {"outcome", outcome_name(r.outcome)}});
    if (r.outcome != Outcome::kCompleted) h2_ok = false;
    // Rows come in pairs: H2 then Kanayama+PI on the same scenario and trajectory.
    if (i % 2 == 1 && rows[i - 1].m.rms_m > r.m.rms_m) {
      if (!a.out.json)
        fmt::print("  -> H2 is worse than the baseline here by {:.3f} mm RMS\n",
                   (rows[i - 1].m.rms_m - r.m.rms_m) * 1e3);
      if (r.scenario == "reference") h2_ok = false;
    }
  }
  if (a.out.json) {
    fmt::print(
        "{}\n",
        nlohmann::json{{"rows", out}, {"virtual_s", total_virtual}, {"wall_s", total_wall}}.dump(
            2));
  } else {
    fmt::print(
        "emulator speed: {:.1f} s of virtual time in {:.3f} s of wall time = {:.0f}x real time (1 "
        "kHz plant, "
        "100 Hz control)\n",
        total_virtual, total_wall, total_virtual / total_wall);
    fmt::print("{}\n",
               h2_ok ? "H2 with these gains is no worse than Kanayama+PI in the reference scenario."
                     : "H2 with these gains is WORSE than Kanayama+PI in the reference scenario "
                       "(or a run failed).");
  }
  ctx.exit_code = h2_ok ? kExitOk : kExitFailure;
}

void setup(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand(
      "bench",
      "H2 vs Kanayama+PI on circle and square, nominal and reference scenarios (emulated)");
  add_robot_options(*cmd, a->robot, {.gains = true});
  add_emulator_options(*cmd, a->emu, {.several = true, .seed = false, .truth_log = false});
  CLI::App& runs = section(*cmd, "Runs");
  one_of(runs.add_option("--traj", a->trajs, "Trajectories (default circle square)"),
         {"circle", "square"})
      ->default_val(std::vector<std::string>{"circle", "square"});
  add_settle_option(runs, a->settle_s);
  add_number_option(runs, "--threshold", a->threshold_m, "Convergence threshold", "m", 0.005, 1e-6,
                    10.0);
  add_output_options(*cmd, a->out, {});
  cmd->callback([a, &ctx] { run_bench(*a, ctx); });
}

GROUND_COMMAND("bench", setup);

}  // namespace
}  // namespace ground::cli
