// ground tx --traj KIND (--port SPEC | --emulate) [options]: upload the robot parameters and
// gains (acknowledged), stream the reference ahead of time, log every byte, report.
//
// Everything is validated before a port is opened or a byte sent (exit 2): the robot and gains
// files, the gain checks, the trajectory and the robot's limits, the port spec and baud, the
// log path, the emulator scenario.
#include <fmt/core.h>

#include <algorithm>
#include <filesystem>
#include <random>

#include "command.hpp"
#include "ground/config.hpp"
#include "ground/emu/scenario.hpp"
#include "ground/error.hpp"
#include "ground/gains.hpp"
#include "ground/io/link.hpp"
#include "ground/io/runlog_writer.hpp"
#include "ground/session.hpp"
#include "ground/session/budget.hpp"
#include "ground/session/requests.hpp"
#include "ground/trajectory_checks.hpp"
#include "ground/trajectory_spec.hpp"
#include "ground/version.hpp"
#include "loop_check.hpp"
#include "mcap_compression.hpp"
#include "options.hpp"
#include "resolve.hpp"
#include "run.hpp"
#include "traj_options.hpp"

namespace ground::cli {
namespace {

struct TxArgs {
  TrajectorySpec traj;
  RobotArgs robot;
  LinkArgs link;
  EmulatorArgs emu;
  LogArgs log;
  std::string mcap;  // --mcap FILE: the run as MCAP, written during the run
  std::string mcap_compression = "zstd";
  ViewArgs view;  // --view[=PORT], --view-bind ADDR
  OutputArgs out;
  LoopArgs loop;  // --force
  std::string anchor = "robot";
  double lead_s = 0.8;
  unsigned period_ms = 20;
  unsigned start_delay_ms = 100;
  double align_s = 2.0;
  double stop_decel = 1.0;
  double settle_s = 2.0;
  double link_timeout_s = 1.0;
  unsigned link_rate_bps = 0;  // --link-rate [bit/s], 0 = the tty's baud, else 115200
  bool resume = false;
};

void run_tx(const TxArgs& a, Context& ctx) {
  // ---- validate everything first ----
  if (a.emu.emulate == !a.link.port.empty()) {
    throw Exit(kExitUsage, a.emu.emulate ? "give either --port or --emulate, not both"
                                         : "no port: give --port PATH|tcp://HOST:PORT|rfcomm://MAC "
                                           "or --emulate");
  }
  const RobotSetup rs = load_robot_setup(a.robot);
  RobotConfig robot = rs.robot;  // as told to the robot (an emulated one: robot_for its scenario)
  const GainsConfig& gains = rs.gains;

  const Pose2 origin{};
  std::shared_ptr<const Trajectory> traj = make_trajectory(a.traj, &origin, command_line_source());
  check_limits(*traj, robot, rs.robot_path);

  RunTarget target;
  target.emulate = a.emu.emulate;
  target.port = a.link.port;
  target.link.baud = a.link.baud;
  target.reopen_for = a.link.reopen_for();
  target.realtime = a.emu.realtime;
  target.truth_log = a.emu.truth_log;
  if (a.view.given()) {
    (void)view_options(a.view);  // a bad port: exit 2 before anything is opened
    // Something to watch: an emulated run with a live view goes at the wall clock's pace.
    if (a.emu.emulate) target.realtime = true;
  }
  if (!a.emu.emulate) {
    io::validate_link_spec(a.link.port, target.link);
    if (!a.emu.truth_log.empty()) throw Exit(kExitUsage, "--truth-log needs --emulate");
  } else {
    target.scenario = resolve_scenario(a.emu.scenario, robot, a.emu.seed);
    robot = emu::robot_for(*target.scenario, robot);  // its control_period_ms, if it gives one
    // Allowed (a real mistake to reproduce), but said before anything starts.
    for (const std::string& w : emu::told_mismatches(*target.scenario, robot)) diag::warn("{}", w);
  }

  RunUi ui;
  ui.quiet = !diag::enabled(diag::Level::kInfo);
  ui.json = a.out.json;
  ui.log_path = run_log_path(a.log, kind_name(a.traj.kind));
  ui.mcap_path = a.mcap;
  ui.mcap_compression = a.mcap_compression;
  ui.view = &a.view;
  check_truth_log(a.emu.truth_log);
  ui.title = fmt::format(
      "{}, {}, {}", kind_name(a.traj.kind),
      detail::controller_display_name(static_cast<std::uint8_t>(gains.controller)),
      a.emu.emulate ? fmt::format("emulator (scenario {})", a.emu.scenario) : a.link.port);

  SessionConfig cfg;
  cfg.params = to_wire(robot);
  cfg.gains = to_wire(gains);
  cfg.trajectory = traj;
  if (a.anchor == "robot" && !a.traj.absolute && !a.traj.centre_m) {
    const TrajectorySpec spec = a.traj;
    cfg.anchor_reference = [spec](const Pose2& c) -> std::shared_ptr<const Trajectory> {
      return make_trajectory(spec, &c, command_line_source());
    };
  }
  cfg.period_ms = static_cast<std::uint16_t>(a.period_ms);
  cfg.lead_s = a.lead_s;
  // The link plan (PROTOCOL.md 9): periods and frames so that each direction stays within half
  // the line; refused before anything is opened when no allowed choice fits.
  std::string rate_source;
  const double byte_rate = link_byte_rate(a.link_rate_bps, target, rate_source);
  std::string why;
  const std::optional<detail::LinkPlan> plan =
      plan_session_link(cfg, byte_rate, std::max(100u, a.period_ms), why);
  if (!plan) throw Exit(kExitUsage, fmt::format("link budget ({}): {}", rate_source, why));
  cfg.start_delay_ms = static_cast<std::uint16_t>(a.start_delay_ms);
  cfg.align_s = a.align_s;
  cfg.stop_decel_mps2 = a.stop_decel;
  cfg.settle_s = a.settle_s;
  cfg.link_timeout_us = static_cast<Micros>(a.link_timeout_s * 1e6);
  cfg.reopen_window_us =
      std::chrono::duration_cast<std::chrono::microseconds>(target.reopen_for).count();
  cfg.resume = a.resume;
  cfg.tool_major = static_cast<std::uint8_t>(kVersionMajor);
  cfg.tool_minor = static_cast<std::uint8_t>(kVersionMinor);
  cfg.session_id = a.emu.emulate ? 1u : static_cast<std::uint32_t>(std::random_device{}());
  Session session(cfg);  // validates the session settings (ConfigError -> exit 2)

  // The discrete-time loop check at the run's conditions: the period the robot is told, an
  // emulated scenario's actuation delay (a real robot's is not known here: 0).
  {
    const LoopCheck lc =
        check_loop(robot, gains, gains.controller,
                   loop_check_options(a.loop, robot,
                                      target.scenario ? target.scenario->actuation_delay_ms : 0.0));
    if (!lc.ok()) {
      const std::string why = fmt::format(
          "{}: the discrete-time loop check fails ({}, control period {:g} ms, actuation delay "
          "{:g} ms): {}",
          rs.gains_path, controller_name(gains.controller), lc.control_period_ms,
          lc.actuation_delay_ms, lc.reason());
      if (!a.loop.force) throw ConfigError(why + " (`ground gains` shows it; --force runs anyway)");
      diag::warn("{} (--force: running anyway)", why);
    } else {
      double worst = 0;
      for (const LoopCase& c : lc.cases) worst = std::max(worst, c.spectral_radius);
      diag::debug("discrete-time loop check: pass (max |lambda| {:.4f}; {:.2f} s)", worst,
                  lc.wall_s);
    }
  }

  nlohmann::json header = base_header(ctx.argv, target);
  header["robot"] = robot.to_json();
  header["robot_file"] = rs.robot_path;
  header["gains"] = gains.to_json();
  header["gains_file"] = rs.gains_path;
  header["trajectory"] = a.traj.to_log_json();
  header["trajectory_text"] = traj->describe();
  header["session"] = session_header(cfg, a.anchor, a.link_timeout_s);
  header["link_plan"] = {{"byte_rate_Bps", plan->byte_rate},
                         {"rate_from", rate_source},
                         {"telemetry_period_ms", plan->traffic.telemetry_period_ms},
                         {"sample_period_ms", plan->traffic.sample_period_ms},
                         {"samples_per_frame", plan->traffic.samples_per_frame},
                         {"send_interval_ms", static_cast<double>(cfg.send_interval_us) / 1e3},
                         {"lead_s", cfg.lead_s},
                         {"robot_to_ground_Bps", plan->budget.down.bytes_per_s},
                         {"ground_to_robot_Bps", plan->budget.up.bytes_per_s},
                         {"robot_to_ground_fraction", plan->down_fraction},
                         {"ground_to_robot_fraction", plan->up_fraction},
                         {"changed", plan->changed}};
  ui.plan_text = fmt::format("link plan ({}): {}{}", rate_source, plan->describe(),
                             plan->changed ? fmt::format("; lead {:.2f} s", cfg.lead_s) : "");

  AnalyzerOptions analysis;
  analysis.settle_s = a.settle_s;
  if (gains.h2_weights) analysis.g212 = gains.h2_weights->G212;
  analysis.keep_points = false;

  const RunResult r = execute_run(session, target, ui, header, analysis);
  ctx.exit_code = r.exit_code;
}

void setup(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<TxArgs>();
  CLI::App* cmd = app.add_subcommand(
      "tx",
      "Drive the robot along a trajectory: upload params and gains, stream setpoints, log, report");
  add_trajectory_options(section(*cmd, "Trajectory"), a->traj, "--traj")->required();
  add_robot_options(*cmd, a->robot, {.gains = true, .controller = true});
  add_loop_options(*cmd, a->loop, {.force = true});

  CLI::App& run = section(*cmd, "Run");
  one_of(run.add_option("--anchor", a->anchor,
                        "Where the trajectory starts: at the robot's pose, or at the origin "
                        "(default robot)"),
         {"robot", "origin"})
      ->default_val("robot");
  add_number_option(run, "--lead", a->lead_s, "Reference kept buffered ahead of the robot", "s",
                    0.8, 0.05, 10.0);
  add_number_option(run, "--sample-period-ms", a->period_ms, "Setpoint sample period", "ms", 20u, 5,
                    200);
  add_number_option(run, "--start-delay-ms", a->start_delay_ms, "START delay", "ms", 100u, 0, 5000);
  add_number_option(run, "--align", a->align_s,
                    "With a robot that has an INS: START no sooner than this after the handshake, "
                    "the robot standing still, for its INS heading to align (0: no wait)",
                    "s", 2.0, 0.0, 30.0);
  add_number_option(run, "--stop-decel", a->stop_decel, "Deceleration of a STOP", "m/s^2", 1.0,
                    0.05, 10.0);
  add_settle_option(run, a->settle_s);
  run.add_flag("--resume", a->resume,
               "After a reopened link, re-anchor the reference at the robot and continue");

  CLI::App& link = add_link_options(*cmd, a->link, LinkUse::kDrive);
  add_number_option(link, "--link-timeout", a->link_timeout_s,
                    "No frame from the robot this long is a lost link", "s", 1.0, 0.1, 60.0);
  link.add_option("--link-rate", a->link_rate_bps,
                  "The line's rate each way for the link budget (8N1: bytes = bits / 10) "
                  "[bit/s] (default a tty's --baud, an emulated link's baud, else 115200; in "
                  "[300, 100000000])")
      ->check(number_check())
      ->check(CLI::Range(300u, 100000000u).description(""));
  add_emulator_options(*cmd, a->emu, {.emulate = true, .realtime = true});
  cmd->get_option("--port")->excludes(cmd->get_option("--emulate"));
  add_log_options(*cmd, a->log);
  CLI::Option* mcap =
      section(*cmd, "Log")
          .add_option("--mcap", a->mcap,
                      "Also write the run as MCAP (Foxglove, PlotJuggler; channels in the README), "
                      "during the run, put in place at its end ('-' for stdout)")
          ->type_name("FILE");
  add_mcap_compression_option(section(*cmd, "Log"), a->mcap_compression, mcap);
  add_view_options(*cmd, a->view);
  add_output_options(*cmd, a->out, {});
  cmd->footer(
      "With --view and --emulate the run goes in real time (as --realtime).\n"
      "Before anything is opened the gains pass the discrete-time loop check of `ground gains` at "
      "the run's control period (and an emulated scenario's actuation delay); gains that fail it "
      "are refused (exit 2) unless --force.\n"
      "Exit codes: 0 done, 2 usage or configuration error (nothing opened or sent), 3 link error "
      "or link lost, 4 robot refused or faulted, 5 completed but the log is incomplete (a write "
      "error), 1 completed but the --mcap file could not be written, 130 interrupted (Ctrl-C: "
      "STOP; again: ESTOP; the live view's STOP and ESTOP buttons alike).");
  cmd->callback([a, &ctx] { run_tx(*a, ctx); });
}

GROUND_COMMAND("tx", setup);

}  // namespace
}  // namespace ground::cli
