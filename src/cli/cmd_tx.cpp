// ground tx --traj KIND (--port SPEC | --emulate) [options]: upload the robot parameters and
// gains (acknowledged), stream the reference ahead of time, log every byte, report.
//
// Everything is validated before a port is opened or a byte sent (exit 2): the robot and gains
// files, the gain checks, the trajectory and the robot's limits, the port spec and baud, the
// log path, the emulator scenario.
#include <fmt/core.h>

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
#include "ground/trajectory_checks.hpp"
#include "ground/trajectory_spec.hpp"
#include "ground/version.hpp"
#include "run.hpp"
#include "traj_options.hpp"

namespace ground::cli {
namespace {

struct TxArgs {
  TrajectorySpec traj;
  std::string port;
  bool emulate = false;
  unsigned baud = 115200;
  std::string robot_file = "config/robot.json";
  std::string gains_file = "config/gains.json";
  std::string controller;  // "" = the gains file's
  std::string scenario = "nominal";
  std::optional<std::uint64_t> seed;
  std::string anchor = "robot";
  double lead_s = 0.5;
  unsigned period_ms = 20;
  unsigned start_delay_ms = 100;
  double stop_decel = 1.0;
  double settle_s = 2.0;
  double link_timeout_s = 1.0;
  double reopen_for_s = 5.0;
  bool resume = false;
  std::string log_path;
  std::string log_dir = "runs";
  bool no_log = false;
  bool quiet = false;
  bool json = false;
  bool realtime = false;
  std::string truth_log;
};

// Resolves --scenario: a name in config/scenarios/ or a path.
std::string scenario_path(const std::string& s) {
  if (s.find('/') != std::string::npos || s.ends_with(".json")) return s;
  return find_config("config/scenarios/" + s + ".json");
}

void run_tx(const TxArgs& a, Context& ctx) {
  // ---- validate everything first ----
  if (a.emulate == !a.port.empty()) {
    throw Exit(kExitUsage, a.emulate ? "give either --port or --emulate, not both"
                                     : "no port: give --port PATH|tcp://HOST:PORT|rfcomm://MAC or --emulate");
  }
  const std::string robot_path = find_config(a.robot_file);
  const std::string gains_path = find_config(a.gains_file);
  const RobotConfig robot = RobotConfig::load(robot_path);
  GainsConfig gains = GainsConfig::load(gains_path);
  if (!a.controller.empty()) gains.controller = a.controller == "h2" ? Controller::h2 : Controller::kanayama_pi;
  require_valid(design_gains(gains, &robot), gains_path);

  const Pose2 origin{};
  std::shared_ptr<const Trajectory> traj = make_trajectory(a.traj, &origin, command_line_source());
  check_limits(*traj, robot, robot_path);

  RunTarget target;
  target.emulate = a.emulate;
  target.port = a.port;
  target.link.baud = a.baud;
  target.reopen_for = std::chrono::milliseconds(static_cast<long>(a.reopen_for_s * 1000));
  target.realtime = a.realtime;
  target.truth_log = a.truth_log;
  if (!a.emulate) {
    io::validate_link_spec(a.port, target.link);
    if (!a.truth_log.empty()) throw Exit(kExitUsage, "--truth-log needs --emulate");
  } else {
    target.scenario = emu::load_scenario(scenario_path(a.scenario), a.scenario, robot);
    if (a.seed) target.scenario->seed = *a.seed;
  }

  RunUi ui;
  ui.quiet = a.quiet;
  ui.json = a.json;
  if (!a.no_log) {
    ui.log_path = a.log_path.empty() ? io::default_log_path(a.log_dir, kind_name(a.traj.kind)) : a.log_path;
    if (std::filesystem::exists(ui.log_path)) {
      throw Exit(kExitUsage, fmt::format("log file {} already exists; it is never overwritten (choose another --log)",
                                         ui.log_path));
    }
  }
  for (const std::string* f : {&a.truth_log}) {
    if (!f->empty() && std::filesystem::exists(*f))
      throw Exit(kExitUsage, fmt::format("truth log {} already exists; it is never overwritten", *f));
  }
  ui.title = fmt::format("{}, {}, {}", kind_name(a.traj.kind), gains.controller == Controller::h2 ? "H2" : "Kanayama+PI",
                         a.emulate ? fmt::format("emulator (scenario {})", a.scenario) : a.port);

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
  cfg.start_delay_ms = static_cast<std::uint16_t>(a.start_delay_ms);
  cfg.stop_decel_mps2 = a.stop_decel;
  cfg.settle_s = a.settle_s;
  cfg.link_timeout_us = static_cast<Micros>(a.link_timeout_s * 1e6);
  cfg.resume = a.resume;
  cfg.tool_major = static_cast<std::uint8_t>(kVersionMajor);
  cfg.tool_minor = static_cast<std::uint8_t>(kVersionMinor);
  cfg.session_id = a.emulate ? 1u : static_cast<std::uint32_t>(std::random_device{}());
  Session session(cfg);  // validates the session settings (ConfigError -> exit 2)

  nlohmann::json header = base_header(ctx.argv, target);
  header["robot"] = robot.to_json();
  header["robot_file"] = robot_path;
  header["gains"] = gains.to_json();
  header["gains_file"] = gains_path;
  header["trajectory"] = a.traj.to_json();
  header["trajectory_text"] = traj->describe();
  header["session"] = {{"period_ms", cfg.period_ms},     {"lead_s", cfg.lead_s},
                       {"start_delay_ms", cfg.start_delay_ms}, {"stop_decel_mps2", cfg.stop_decel_mps2},
                       {"settle_s", cfg.settle_s},       {"anchor", a.anchor},
                       {"resume", cfg.resume},           {"link_timeout_s", a.link_timeout_s}};

  AnalyzerOptions analysis;
  analysis.settle_s = a.settle_s;
  if (gains.h2_weights) analysis.g212 = gains.h2_weights->G212;
  analysis.keep_points = false;

  const RunResult r = execute_run(session, target, ui, header, analysis);
  ctx.exit_code = r.exit_code;
}

void setup(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<TxArgs>();
  CLI::App* cmd = app.add_subcommand("tx", "Drive the robot along a trajectory: upload params and gains, stream setpoints, log, report");
  add_trajectory_options(*cmd, a->traj, "--traj")->required();
  auto* port = cmd->add_option("--port,-p", a->port, "Port: a tty path (/dev/rfcomm0, /dev/ttyUSB0, /dev/pts/N), tcp://HOST:PORT or rfcomm://MAC[/CH]");
  auto* emulate = cmd->add_flag("--emulate", a->emulate, "Run against the built-in emulator, in virtual time");
  port->excludes(emulate);
  cmd->add_option("--baud", a->baud, "Serial baud rate (standard rates)")->default_val(115200);
  cmd->add_option("--robot", a->robot_file, "Robot parameters (JSON)")->default_val("config/robot.json");
  cmd->add_option("--gains", a->gains_file, "Controller gains (JSON)")->default_val("config/gains.json");
  cmd->add_option("--controller", a->controller, "Override the gains file's controller")
      ->check(CLI::IsMember({"h2", "kanayama_pi"}));
  cmd->add_option("--scenario", a->scenario, "Emulator scenario: a name in config/scenarios/ or a JSON file")
      ->default_val("nominal");
  cmd->add_option("--seed", a->seed, "Emulator seed (overrides the scenario's)");
  cmd->add_option("--anchor", a->anchor, "Where the trajectory starts: at the robot's pose, or at the origin")
      ->check(CLI::IsMember({"robot", "origin"}))->default_val("robot");
  cmd->add_option("--lead", a->lead_s, "Reference kept buffered ahead of the robot [s]")->default_val(0.5)
      ->check(number_check())->check(CLI::Range(0.05, 10.0));
  cmd->add_option("--period-ms", a->period_ms, "Setpoint sample period [ms]")->default_val(20)->check(number_check())->check(CLI::Range(5, 200));
  cmd->add_option("--start-delay-ms", a->start_delay_ms, "START delay [ms]")->default_val(100)->check(number_check())->check(CLI::Range(0, 5000));
  cmd->add_option("--stop-decel", a->stop_decel, "Deceleration of a STOP [m/s^2]")->default_val(1.0)
      ->check(number_check())->check(CLI::Range(0.05, 10.0));
  cmd->add_option("--settle", a->settle_s, "Tracking error statistics count from this trajectory time [s]")
      ->default_val(2.0)->check(number_check())->check(CLI::Range(0.0, 3600.0));
  cmd->add_option("--link-timeout", a->link_timeout_s, "No frame from the robot this long is a lost link [s]")
      ->default_val(1.0)->check(number_check())->check(CLI::Range(0.1, 60.0));
  cmd->add_option("--reopen-for", a->reopen_for_s, "After a lost link, try to reopen the port this long [s]")
      ->default_val(5.0)->check(number_check())->check(CLI::Range(0.0, 600.0));
  cmd->add_flag("--resume", a->resume, "After a reopened link, re-anchor the reference at the robot and continue");
  cmd->add_option("--log", a->log_path, "Run log file (default runs/<UTC time>-<traj>.glog; never overwritten)");
  cmd->add_option("--log-dir", a->log_dir, "Directory of default log files")->default_val("runs");
  cmd->add_flag("--no-log", a->no_log, "Do not write a run log");
  cmd->add_flag("--quiet,-q", a->quiet, "Only warnings, errors and the summary");
  cmd->add_flag("--json", a->json, "Print the summary as JSON on stdout");
  cmd->add_flag("--realtime", a->realtime, "With --emulate: run at wall-clock speed");
  cmd->add_option("--truth-log", a->truth_log, "With --emulate: write the emulator's truth log here");
  cmd->footer(
      "Exit codes: 0 done, 2 usage or configuration error (nothing opened or sent), 3 link error or "
      "link lost, 4 robot refused or faulted, 130 interrupted (Ctrl-C: STOP; again: ESTOP).");
  cmd->callback([a, &ctx] { run_tx(*a, ctx); });
}

GROUND_COMMAND("tx", setup);

}  // namespace
}  // namespace ground::cli
