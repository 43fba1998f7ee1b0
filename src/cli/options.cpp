#include "options.hpp"

#include <filesystem>

#include <fmt/core.h>

#include "command.hpp"
#include "ground/io/runlog_writer.hpp"
#include "ground/jsonconf.hpp"

namespace ground::cli {

CLI::App& section(CLI::App& app, const std::string& name) {
  for (CLI::App* g : app.get_subcommands(
           [&](const CLI::App* s) { return s->get_name().empty() && s->get_group() == name; })) {
    return *g;
  }
  return *app.add_option_group(name);
}

namespace {

class SectionFormatter : public CLI::Formatter {
 public:
  std::string make_expanded(const CLI::App* sub) const override {
    if (!sub->get_name().empty()) return CLI::Formatter::make_expanded(sub);
    std::string out = "\n" + sub->get_group() + ":\n";
    for (const CLI::Option* o : sub->get_options({})) {
      if (o->get_group().empty() || o == sub->get_help_ptr() || o == sub->get_help_all_ptr()) {
        continue;  // hidden, or the group's own --help
      }
      out += make_option(o, !o->nonpositional());
    }
    return out;
  }
};

}  // namespace

std::shared_ptr<CLI::Formatter> section_formatter() {
  return std::make_shared<SectionFormatter>();
}

const CLI::Validator& number_check() {
  // jsonconf::parse_decimal, the one number parser: no NaN, infinity, hex or overflow.
  static const CLI::Validator v(
      [](std::string& s) {
        return jsonconf::parse_decimal(s) ? std::string() : "\"" + s + "\" is not a number";
      },
      /*validator_desc=*/"", "NUMBER");
  return v;
}

const CLI::Validator& unsigned_check() {
  static const CLI::Validator v(
      [](std::string& s) {
        return jsonconf::parse_unsigned(s)
                   ? std::string()
                   : "\"" + s + "\" is not an integer in [0, 18446744073709551615]";
      },
      /*validator_desc=*/"", "UINT");
  return v;
}

const CLI::Validator& path_check() {
  static const CLI::Validator v(
      [](std::string& s) {
        return s.empty() ? std::string("an empty path: give a file name") : std::string();
      },
      /*validator_desc=*/"", "FILE");
  return v;
}

CLI::App& add_robot_options(CLI::App& app, RobotArgs& args, const RobotOptions& which) {
  CLI::App& g = section(app, "Robot");
  if (which.optional_robot_use) {
    args.robot_file.clear();
    g.add_option("--robot", args.robot_file,
                 fmt::format("Robot parameters (JSON): {}", which.optional_robot_use))
        ->type_name("FILE");
  } else {
    g.add_option("--robot", args.robot_file, "Robot parameters (JSON)")
        ->type_name("FILE")
        ->default_val("config/robot.json");
  }
  if (which.gains) {
    g.add_option("--gains", args.gains_file, "Controller gains (JSON)")
        ->type_name("FILE")
        ->default_val("config/gains.json");
  }
  if (which.controller) {
    g.add_option("--controller", args.controller, "Override the gains file's controller")
        ->check(CLI::IsMember({"h2", "kanayama_pi"}));
  }
  return g;
}

CLI::App& add_link_options(CLI::App& app, LinkArgs& args, LinkUse use) {
  CLI::App& g = section(app, "Link");
  switch (use) {
    case LinkUse::kDrive:
      g.add_option("--port,-p", args.port,
                   "Port: a tty path (/dev/rfcomm0, /dev/ttyUSB0, /dev/pts/N), tcp://HOST:PORT or "
                   "rfcomm://MAC[/CH]");
      break;
    case LinkUse::kRestream:
      g.add_option("--to", args.port,
                   "Re-stream the recorded run to a port (tty path, tcp://HOST:PORT, "
                   "rfcomm://MAC) or 'emulate'");
      break;
    case LinkUse::kServe:
      g.add_flag("--pty", args.pty, "Create a pseudo-terminal pair; print the path to open");
      g.add_option("--port", args.port, "Serve on an existing tty");
      g.add_option("--listen", args.listen,
                   "Serve on tcp://HOST:PORT (loopback unless --allow-remote)");
      g.add_flag("--allow-remote", args.allow_remote, "Allow --listen on a non-loopback address");
      break;
  }
  g.add_option("--baud", args.baud,
               use == LinkUse::kServe ? "Wire rate the bytes are paced at"
                                      : "Serial baud rate (standard rates)")
      ->default_val(115200)
      ->check(number_check());
  if (use == LinkUse::kServe) {
    g.add_flag("--no-pace", args.no_pace, "Do not pace bytes at the baud rate");
  } else {
    add_number_option(g, "--reopen-for", args.reopen_for_s,
                      "After a lost link, try to reopen the port this long [s]", 5.0, 0.0, 600.0);
  }
  return g;
}

CLI::App& add_log_options(CLI::App& app, LogArgs& args) {
  CLI::App& g = section(app, "Log");
  g.add_option("--log", args.path,
               "Run log file (default <log dir>/<UTC time>-<trajectory>.glog; never "
               "overwritten; its directory must exist)")
      ->check(path_check());
  g.add_option("--log-dir", args.dir,
               "Directory of default log files (created when it is the default, runs/; any other "
               "must exist)")
      ->default_val("runs")
      ->check(path_check());
  g.add_flag("--no-log", args.none, "Do not write a run log");
  return g;
}

namespace {

// The directory a new file goes in must exist (a typo never creates directories).
void check_parent_dir(const std::string& path, const char* what) {
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (!dir.empty() && !std::filesystem::is_directory(dir)) {
    throw Exit(kExitUsage,
               fmt::format("{} {}: directory {} does not exist", what, path, dir.string()));
  }
}

}  // namespace

std::string run_log_path(const LogArgs& args, const std::string& what) {
  if (args.none) return {};
  if (args.path.empty()) {
    if (args.dir == LogArgs{}.dir) {
      std::error_code ec;  // the default runs/ is created (one level, in the current directory)
      std::filesystem::create_directory(args.dir, ec);
    } else if (!std::filesystem::is_directory(args.dir)) {
      throw Exit(kExitUsage,
                 fmt::format("--log-dir {}: directory {} does not exist", args.dir, args.dir));
    }
  }
  const std::string path = args.path.empty() ? io::default_log_path(args.dir, what) : args.path;
  if (std::filesystem::exists(path)) {
    throw Exit(kExitUsage, fmt::format("log file {} already exists; it is never overwritten "
                                       "(choose another --log)",
                                       path));
  }
  check_parent_dir(path, "--log");
  return path;
}

CLI::App& add_emulator_options(CLI::App& app, EmulatorArgs& args, const EmulatorOptions& which) {
  CLI::App& g = section(app, "Emulator");
  if (which.emulate) {
    g.add_flag("--emulate", args.emulate,
               "Use the built-in emulator (in process, virtual time) instead of a port");
  }
  const std::string scenario_help = "Scenario: a name in config/scenarios/ or a JSON file";
  if (which.several) {
    g.add_option("--scenario", args.scenarios, scenario_help + " (several)")
        ->default_val(args.scenarios);
  } else if (which.scenario_default) {
    args.scenario.clear();
    g.add_option("--scenario", args.scenario,
                 fmt::format("{} (default: {})", scenario_help, which.scenario_default));
  } else {
    g.add_option("--scenario", args.scenario, scenario_help)->default_val(args.scenario);
  }
  if (which.seed)
    g.add_option("--seed", args.seed, "Seed (overrides the scenario's)")->check(unsigned_check());
  if (which.realtime) {
    g.add_flag("--realtime", args.realtime, "With --emulate: run at wall-clock speed");
  }
  if (which.truth_log) {
    g.add_option("--truth-log", args.truth_log,
                 "Write the emulator's true pose and error (TRUTH records) here")
        ->check(path_check());
  }
  return g;
}

void check_truth_log(const std::string& path) {
  if (!path.empty() && std::filesystem::exists(path)) {
    throw Exit(kExitUsage,
               fmt::format("truth log {} already exists; it is never overwritten", path));
  }
  if (!path.empty()) check_parent_dir(path, "--truth-log");
}

CLI::App& add_output_options(CLI::App& app, OutputArgs& args, const OutputOptions& which) {
  CLI::App& g = section(app, "Output");
  if (which.json) g.add_flag("--json", args.json, "Print the result as JSON on stdout");
  if (which.quiet) {
    g.add_flag("--quiet,-q", args.quiet,
               "No progress or information messages on stderr (warnings and errors still)");
  }
  return g;
}

namespace {
constexpr const char* kSettleHelp = "Tracking error statistics count from this trajectory time [s]";
}  // namespace

CLI::Option* add_settle_option(CLI::App& app, double& settle_s) {
  return add_number_option(app, "--settle", settle_s, kSettleHelp, 2.0, 0.0, 3600.0);
}

CLI::Option* add_settle_option(CLI::App& app, std::optional<double>& settle_s) {
  return app.add_option("--settle", settle_s, std::string(kSettleHelp) + " (default: the run's)")
      ->check(number_check())
      ->check(CLI::Range(0.0, 3600.0));
}

}  // namespace ground::cli
