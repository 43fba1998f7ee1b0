// ground replay LOG [--json] [--csv FILE|-] [--plot FILE.svg]: summary, CSV export and plots of
// a recorded run, decoded with the same codec and analysed by the same code as `ground tx`.
// ground replay --compare A.glog B.glog [--json] [--plot FILE.svg]: two runs side by side.
// ground replay LOG --to PORT|emulate [--speed X|max]: the recorded params, gains and setpoints
// sent again through the live session of `ground tx`, logging a new run.
//
// Errors (exit 2, nothing opened or sent): a missing or unreadable file, not a run log, a log
// of a newer format version, a corrupt header, a bad --speed, a recording that cannot be
// re-streamed (no params, gains or complete reference), a reference over the robot's limits.
#include <fmt/core.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>

#include "command.hpp"
#include "ground/config.hpp"
#include "ground/derived_trajectory.hpp"
#include "ground/emu/scenario.hpp"
#include "ground/error.hpp"
#include "ground/io/link.hpp"
#include "ground/io/runlog_writer.hpp"
#include "ground/mcap_export.hpp"
#include "ground/runlog.hpp"
#include "ground/session.hpp"
#include "ground/version.hpp"
#include "mcap_compression.hpp"
#include "options.hpp"
#include "output_file.hpp"
#include "replay_plot.hpp"
#include "replay_report.hpp"
#include "replay_stream.hpp"
#include "resolve.hpp"
#include "run.hpp"

namespace ground::cli {
namespace {

struct ReplayArgs {
  std::string log;
  std::vector<std::string> compare;
  OutputArgs out;
  std::string csv;
  std::string plot;
  std::string mcap;
  std::string mcap_compression = "zstd";
  std::optional<double> settle_s;
  // Re-streaming.
  LinkArgs to;       // to.port: --to
  EmulatorArgs emu;  // emu.scenario "" = the recorded run's
  std::string speed = "1";
  LogArgs new_log;
  ViewArgs view;  // --view: the log played in the browser, or the re-streamed run live
};

void write_text_file(const std::string& path, const std::string& text, const char* what) {
  write_output_file(path, text, what);
}

// Fails before anything is written when an output file cannot be created (its directory is
// missing): checked up front so a bad path is a usage error.
void check_writable(const std::string& path, const char* option) {
  if (path.empty() || path == "-") return;
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (!dir.empty() && !std::filesystem::is_directory(dir)) {
    throw Exit(kExitUsage,
               fmt::format("{} {}: directory {} does not exist", option, path, dir.string()));
  }
}

void write_plot(const std::string& path, const std::vector<const replay::LoadedLog*>& logs,
                bool to_stderr) {
  write_text_file(path, replay::render_figure(logs), "--plot");
  fmt::print(to_stderr ? stderr : stdout, "  {:<10} {}\n", "plot", path);
}

// The log's records, in order, through the MCAP exporter into out (--mcap).
std::string export_mcap(const replay::LoadedLog& log, StreamedOutputFile& out,
                        const std::string& compression) {
  std::unique_ptr<runlog::Parser> parser =
      log.path == "-" ? std::make_unique<runlog::Parser>(log.stdin_bytes, "stdin")
                      : std::make_unique<runlog::Parser>(log.path);
  McapRunExporter ex([&out](std::span<const std::uint8_t> b) { out.write(b); }, parser->header(),
                     fmt::format("ground {}", kVersion), mcap_compression(compression));
  while (const std::optional<runlog::Record> r = parser->next())
    ex.record(r->kind, r->t_us, r->payload);
  ex.finish();
  out.commit();
  return fmt::format("{} ({} messages on {} channels, {} bytes)", out.name(),
                     ex.writer().message_count(), McapRunExporter::topics().size(),
                     ex.writer().bytes_written());
}

// ---- summary, CSV, plot, MCAP of one log --------------------------------------------------
void run_summary(const ReplayArgs& a) {
  if (a.out.json && a.csv == "-")
    throw Exit(kExitUsage, "--json and --csv - both write to stdout: give --csv a file");
  if (a.out.json && a.mcap == "-")
    throw Exit(kExitUsage, "--json and --mcap - both write to stdout: give --mcap a file");
  if (a.csv == "-" && a.mcap == "-")
    throw Exit(kExitUsage, "--csv - and --mcap -: only one can be stdout");
  check_writable(a.csv, "--csv");
  check_writable(a.plot, "--plot");
  // Created (a temporary beside it) before anything is read: a path that cannot be written
  // is refused first.
  std::optional<StreamedOutputFile> mcap;
  if (!a.mcap.empty()) mcap.emplace(a.mcap, "--mcap");
  const replay::LoadedLog log =
      replay::load_log(a.log, a.settle_s, !a.csv.empty() || !a.plot.empty());
  // With the CSV on stdout the human summary goes to stderr (with the MCAP there, stdout is
  // already stderr: take_stdout).
  std::FILE* text = a.csv == "-" ? stderr : stdout;
  if (a.out.json) {
    fmt::print("{}\n", replay::summary_json(log).dump(2));
  } else {
    fmt::print(text, "{}", replay::summary_report(log).str());
  }
  if (!a.csv.empty()) {
    std::size_t rows = 0;
    if (a.csv == "-") {
      rows = replay::write_csv(std::cout, log.analysis);
      std::cout.flush();
    } else {
      std::ostringstream out;
      rows = replay::write_csv(out, log.analysis);
      write_output_file(a.csv, out.str(), "--csv");
      if (!a.out.json)
        fmt::print(text, "  {:<10} {} ({} rows, one per telemetry frame)\n", "csv", a.csv, rows);
    }
  }
  if (!a.plot.empty()) {
    write_text_file(a.plot, replay::render_figure({&log}), "--plot");
    if (!a.out.json) fmt::print(text, "  {:<10} {}\n", "plot", a.plot);
  }
  if (mcap) {
    const std::string what = export_mcap(log, *mcap, a.mcap_compression);
    if (!a.out.json) fmt::print(text, "  {:<10} {}\n", "mcap", what);
  }
}

// ---- two logs side by side -----------------------------------------------------------------
void run_compare(const ReplayArgs& a) {
  if (!a.csv.empty()) throw Exit(kExitUsage, "--csv takes one log, not --compare");
  if (!a.mcap.empty()) throw Exit(kExitUsage, "--mcap takes one log, not --compare");
  check_writable(a.plot, "--plot");
  const replay::LoadedLog la = replay::load_log(a.compare[0], a.settle_s, !a.plot.empty());
  const replay::LoadedLog lb = replay::load_log(a.compare[1], a.settle_s, !a.plot.empty());
  if (a.out.json) {
    fmt::print("{}\n", replay::compare_json(la, lb).dump(2));
  } else {
    fmt::print("{}", replay::compare_table(la, lb));
  }
  if (!a.plot.empty()) {
    write_text_file(a.plot, replay::render_figure({&la, &lb}), "--plot");
    if (!a.out.json) fmt::print("\n  {:<10} {}\n", "plot", a.plot);
  }
}

template <class T>
T header_value(const nlohmann::json& h, const char* section, const char* key, T fallback) {
  const auto s = h.find(section);
  if (s == h.end() || !s->is_object()) return fallback;
  const auto v = s->find(key);
  if (v == s->end() || v->is_null()) return fallback;
  try {
    return v->get<T>();
  } catch (const nlohmann::json::exception&) {
    return fallback;
  }
}

// ---- re-streaming --------------------------------------------------------------------------
void run_restream(const ReplayArgs& a, Context& ctx) {
  // ---- validate everything first: nothing is opened or sent before this block ends ----
  const bool emulate = a.emu.emulate || a.to.port == "emulate";
  if (a.emu.emulate && !a.to.port.empty() && a.to.port != "emulate") {
    throw Exit(kExitUsage, "give either --to PORT or --emulate, not both");
  }
  if (!a.csv.empty())
    throw Exit(kExitUsage,
               "--csv takes a log to export; with --to, export the new run's log instead");
  check_writable(a.plot, "--plot");
  const std::optional<double> speed = replay::parse_speed(a.speed);
  if (!speed && !emulate) {
    throw Exit(
        kExitUsage,
        "--speed max runs the in-process emulator as fast as it goes: it needs --emulate (or --to "
        "emulate); a real robot runs at a factor in (0, 100]");
  }
  const replay::LoadedLog original = replay::load_log(a.log, a.settle_s, !a.plot.empty());
  const nlohmann::json& oh = original.analysis.header;
  runlog::Parser again(a.log);  // streamed a second time: the TX records
  const replay::RecordedCommands rec = replay::recorded_commands(again);
  if (const std::string why = replay::restream_problem(rec); !why.empty()) {
    throw ConfigError(fmt::format("{}: cannot re-stream: {}", a.log, why));
  }
  if (!oh.contains("robot")) {
    throw ConfigError(fmt::format(
        "{}: cannot re-stream: the header has no robot configuration (needed to check the "
        "reference against the robot's limits)",
        a.log));
  }
  const RobotConfig robot = RobotConfig::from_json(oh["robot"], a.log + ": header robot");

  std::shared_ptr<const Trajectory> traj = make_sampled(rec.samples, rec.period_ms / 1000.0);
  if (speed && *speed != 1.0) traj = make_time_scaled(traj, *speed);
  replay::check_restream_limits(*traj, speed.value_or(1.0), robot, a.log + " (header robot)");

  RunTarget target;
  target.emulate = emulate;
  target.link.baud = a.to.baud;
  target.reopen_for = a.to.reopen_for();
  target.truth_log = a.emu.truth_log;
  target.realtime = emulate && speed.has_value();  // a factor is relative to the wall clock
  if (!emulate) {
    target.port = a.to.port;
    io::validate_link_spec(a.to.port, target.link);
    if (!a.emu.truth_log.empty())
      throw Exit(kExitUsage, "--truth-log needs the emulator (--emulate or --to emulate)");
  } else if (!a.emu.scenario.empty()) {
    target.scenario = resolve_scenario(a.emu.scenario, robot);
  } else if (const auto s = oh.find("scenario"); s != oh.end() && s->is_object()) {
    // The recorded run's scenario, exactly as its header holds it (the name is not a field).
    nlohmann::json file = *s;
    const std::string name = file.value("name", std::string("recorded"));
    file.erase("name");
    target.scenario = emu::make_scenario(file, name, robot);
  } else {
    target.scenario = resolve_scenario("nominal", robot);
  }
  if (target.scenario && a.emu.seed) target.scenario->seed = *a.emu.seed;

  RunUi ui;
  ui.quiet = !diag::enabled(diag::Level::kInfo);
  ui.json = a.out.json;
  const std::string kind = oh.contains("trajectory") && oh["trajectory"].is_object()
                               ? oh["trajectory"].value("kind", std::string("run"))
                               : std::string("run");
  ui.log_path = run_log_path(a.new_log, "replay-" + kind);
  ui.mcap_path = a.mcap;  // the new run, written as it goes
  ui.mcap_compression = a.mcap_compression;
  ui.view = &a.view;  // the new run, live
  if (a.view.given()) {
    (void)view_options(a.view);
    if (emulate) target.realtime = true;  // --speed max: at the wall clock's pace
  }
  if (a.new_log.none && !a.plot.empty()) {
    throw Exit(kExitUsage, "--plot with --to plots the new run from its log: drop --no-log");
  }
  check_truth_log(a.emu.truth_log);
  const std::string speed_text = speed ? fmt::format("{:g}", *speed) : std::string("max");
  ui.title = fmt::format(
      "replay of {} at speed {}, {}, {}", std::filesystem::path(a.log).filename().string(),
      speed_text, replay::controller_title(original.analysis.summary.controller),
      emulate ? fmt::format("emulator (scenario {})", target.scenario->name) : a.to.port);

  SessionConfig cfg;
  cfg.params = rec.params->raw;
  cfg.gains = rec.gains->raw;
  cfg.trajectory = traj;
  cfg.period_ms = rec.period_ms;
  cfg.lead_s = header_value(oh, "session", "lead_s", 0.5);
  cfg.start_delay_ms = rec.start_delay_ms.value_or(
      header_value<std::uint16_t>(oh, "session", "start_delay_ms", 100));
  cfg.stop_decel_mps2 =
      header_value(oh, "session", "stop_decel_mps2", rec.stop_decel_mps2.value_or(1.0));
  // Logs from before the INS alignment wait had none.
  cfg.align_s = header_value(oh, "session", "align_s", 0.0);
  cfg.settle_s = original.options.settle_s;
  cfg.link_timeout_us =
      static_cast<Micros>(header_value(oh, "session", "link_timeout_s", 1.0) * 1e6);
  cfg.reopen_window_us =
      std::chrono::duration_cast<std::chrono::microseconds>(target.reopen_for).count();
  cfg.resume = false;  // the recorded reference is re-sent as it was, never re-anchored
  // The new link's byte rate, as tx takes it (the recorded sample periods are kept).
  std::string rate_source;
  cfg.link_byte_rate = link_byte_rate(0, target, rate_source);
  cfg.tool_major = static_cast<std::uint8_t>(kVersionMajor);
  cfg.tool_minor = static_cast<std::uint8_t>(kVersionMinor);
  cfg.session_id = emulate ? 1u : static_cast<std::uint32_t>(std::random_device{}());
  Session session(cfg);  // validates the session settings (ConfigError -> exit 2)

  nlohmann::json header = base_header(ctx.argv, target);
  for (const char* key : {"robot", "robot_file", "gains", "gains_file", "trajectory"}) {
    if (oh.contains(key)) header[key] = oh[key];
  }
  header["trajectory_text"] = fmt::format(
      "{} recorded setpoints every {} ms from {}{} ({})", rec.samples.size(), rec.period_ms, a.log,
      speed && *speed != 1.0 ? fmt::format(" at {:g}x", *speed) : "",
      oh.value("trajectory_text", std::string("?")));
  header["session"] = session_header(cfg, "recorded", cfg.link_timeout_us / 1e6);
  header["replay_of"] = {{"log", a.log},
                         {"wall_clock_start", oh.value("wall_clock_start", std::string())},
                         {"speed", speed_text}};

  AnalyzerOptions analysis = original.options;
  analysis.keep_points = false;

  const RunResult r = execute_run(session, target, ui, header, analysis);
  ctx.exit_code = r.exit_code;

  const RunSummary& o = original.analysis.summary;
  if (!a.out.json) {
    fmt::print("  {:<26} rms {}, max {} ({})\n", "original run", format_length(o.rms_err_m),
               format_length(o.max_err_m), a.log);
  }
  if (!a.plot.empty()) {
    const replay::LoadedLog fresh = replay::load_log(ui.log_path, a.settle_s);
    write_plot(a.plot, {&original, &fresh}, a.out.json);
  }
}

void run_replay(const ReplayArgs& a, Context& ctx) {
  const bool restream = !a.to.port.empty() || a.emu.emulate;
  if (!a.compare.empty()) {
    if (!a.log.empty()) throw Exit(kExitUsage, "give either LOG or --compare A B, not both");
    if (restream) throw Exit(kExitUsage, "--compare does not re-stream: drop --to/--emulate");
    run_compare(a);
    return;
  }
  if (a.log.empty())
    throw Exit(kExitUsage, "no log: give LOG (a .glog file) or --compare A.glog B.glog");
  if (restream) {
    run_restream(a, ctx);
  } else {
    if (a.speed != "1")
      throw Exit(kExitUsage, "--speed applies to re-streaming: add --to PORT or --emulate");
    if (a.view.given()) {
      (void)view_options(a.view);
      if (!a.csv.empty() || !a.plot.empty() || !a.mcap.empty() || a.out.json)
        throw Exit(kExitUsage,
                   "--view plays the log in the browser until Ctrl-C: give --csv, --plot, "
                   "--mcap or --json in another command");
      run_replay_view(a.log, a.settle_s, a.view);
      return;
    }
    run_summary(a);
  }
}

void setup(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<ReplayArgs>();
  CLI::App* cmd = app.add_subcommand("replay",
                                     "Summarise, export, plot, compare or re-stream recorded runs "
                                     "(.glog files written by ground tx)");
  cmd->add_option("log", a->log, "Run log (.glog; - reads it from stdin)")->type_name("FILE");
  CLI::App& in = section(*cmd, "Recorded runs");
  in.add_option("--compare", a->compare,
                "Two run logs side by side (metrics table; overlaid --plot)")
      ->expected(2);
  add_settle_option(in, a->settle_s);
  CLI::App& out = add_output_options(*cmd, a->out, {});
  out.add_option("--csv", a->csv, "Write one CSV row per telemetry frame to FILE ('-' for stdout)");
  out.add_option("--plot", a->plot,
                 "Write an SVG: path against reference (equal axes) and error over time");
  CLI::Option* mcap =
      out.add_option("--mcap", a->mcap,
                     "Write the run as MCAP (Foxglove, PlotJuggler; channels in the README) to "
                     "FILE ('-' for stdout)")
          ->type_name("FILE");
  add_mcap_compression_option(out, a->mcap_compression, mcap);

  CLI::App& restream = add_link_options(*cmd, a->to, LinkUse::kRestream);
  restream
      .add_option("--speed", a->speed,
                  "Re-streaming speed: the reference played X times faster, X in (0, 100]; "
                  "'max': the in-process emulator as fast as it computes")
      ->default_val("1");
  add_emulator_options(*cmd, a->emu,
                       {.emulate = true, .scenario_default = "the recorded run's, else nominal"});
  add_log_options(*cmd, a->new_log);
  add_view_options(*cmd, a->view);
  cmd->footer(
      "Examples:\n"
      "  ground replay runs/run.glog                      summary\n"
      "  ground replay runs/run.glog --csv run.csv --plot run.svg\n"
      "  ground replay runs/run.glog --mcap run.mcap       for Foxglove Studio\n"
      "  ground replay runs/run.glog --view               play it in a browser (the URL printed)\n"
      "  ground replay --compare a.glog b.glog --plot ab.svg\n"
      "  ground replay runs/run.glog --emulate --speed max   re-stream to the emulator\n"
      "  ground replay runs/run.glog --to /dev/rfcomm0 --speed 0.5\n"
      "Exit codes: 0 done, 2 usage error, missing file, not a run log, newer log format, bad "
      "--speed; 1 an output (--csv, --plot, --mcap) could not be written; "
      "with --to as ground tx (3 link, 4 robot, 5 log incomplete, 130 interrupted).");
  cmd->callback([a, &ctx] {
    try {
      run_replay(*a, ctx);
    } catch (const nlohmann::json::exception& e) {
      // A header value of the wrong type (a CRC-valid header some other tool wrote): a
      // configuration error naming the log, exit 2, never a raw exception.
      std::string m = e.what();
      if (const auto p = m.find("] "); p != std::string::npos) m = m.substr(p + 2);
      const std::string& log = a->log.empty() && !a->compare.empty() ? a->compare[0] : a->log;
      throw ConfigError(fmt::format("{}: header: unexpected value: {}", log, m));
    }
  });
}

GROUND_COMMAND("replay", setup);

}  // namespace
}  // namespace ground::cli
