// ground: command-line ground station for a two-wheeled robot tracking trajectories with a
// nonlinear H2 law. Subcommands live in cmd_*.cpp, one file each.
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <exception>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "build_info.hpp"
#include "command.hpp"
#include "ground/diag.hpp"
#include "ground/error.hpp"
#include "ground/version.hpp"
#include "options.hpp"

namespace ground::cli {
std::vector<Registration>& registry() {
  static std::vector<Registration> commands;
  return commands;
}

namespace {

// Levenshtein distance, for "did you mean".
std::size_t distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag_prev = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag_prev + (a[i - 1] != b[j - 1] ? 1 : 0)});
      diag_prev = up;
    }
  }
  return row[b.size()];
}

// The first word of the command line when it is neither an option nor a subcommand:
// "unknown subcommand txx; did you mean tx?", or listing them all when none is close.
std::optional<std::string> unknown_subcommand(const CLI::App& app, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return std::nullopt;
  const std::string word = argv[1];
  std::vector<std::string> names;
  for (const CLI::App* s : app.get_subcommands({})) {
    if (!s->get_name().empty()) names.push_back(s->get_name());
  }
  if (std::find(names.begin(), names.end(), word) != names.end()) return std::nullopt;
  std::string best;
  std::size_t best_d = 3;  // at most two edits away
  for (const std::string& n : names) {
    const std::size_t d = n.starts_with(word) || word.starts_with(n) ? 1 : distance(word, n);
    if (d < best_d) best_d = d, best = n;
  }
  if (!best.empty()) return fmt::format("unknown subcommand {}; did you mean {}?", word, best);
  return fmt::format("unknown subcommand {}; the subcommands are {}", word, fmt::join(names, ", "));
}

// The exit codes of the subcommands that do not state their own in their footer.
const std::map<std::string, std::string> kExitCodes = {
    {"bench",
     "Exit codes: 0 H2 no worse than Kanayama+PI in the reference scenario (without it in the "
     "run: every run completed), 1 worse (or a run failed), 2 usage or configuration error."},
    {"emu",
     "Exit codes: 0 stopped (Ctrl-C or --duration), 2 usage or configuration error, 3 link "
     "error."},
    {"gains",
     "Exit codes: 0 all checks pass, 1 a check failed, 2 usage error or a file unreadable or "
     "invalid."},
    {"ports", "Exit codes: 0 done (also when no port is found), 2 usage error."},
    {"traj",
     "Exit codes: 0 done, 1 the robot's limits exceeded (--robot) or an output (--csv, --svg) "
     "not written, 2 usage error or an invalid value."},
};

}  // namespace
}  // namespace ground::cli

int main(int argc, char** argv) {
  // A file size limit (RLIMIT_FSIZE) is then a write error (EFBIG), reported, not a kill.
  std::signal(SIGXFSZ, SIG_IGN);
  using namespace ground::cli;
  namespace diag = ground::diag;
  Context ctx;
  ctx.argv.assign(argv, argv + argc);

  // Named "ground" whatever path started it (./build/ground, /usr/bin/ground): the usage line.
  CLI::App app{"ground: PC ground station for a two-wheeled robot with a nonlinear H2 tracking law",
               "ground"};
  app.set_version_flag("--version", [] {
    return fmt::format("ground {}\ncommit {}\nbuild type {}", ground::kVersion, kGitCommit,
                       kBuildType);
  });
  app.formatter(section_formatter());
  app.require_subcommand(1);
  auto& commands = registry();
  std::sort(commands.begin(), commands.end(),
            [](const Registration& a, const Registration& b) { return a.name < b.name; });
  for (auto& c : commands) c.setup(app, ctx);
  // Set after the subcommands, which would otherwise inherit it: each lists its own codes.
  app.footer(
      "Exit codes: 0 done, 1 a check failed, 2 usage or configuration error (nothing opened or "
      "sent), 3 link error or link lost, 4 robot refused or faulted, 130 interrupted; each "
      "subcommand's --help lists its own.\n"
      "Diagnostics (-v, -q, --log-level, --diag-log) are options of every subcommand.");

  for (CLI::App* sub : app.get_subcommands({})) {
    const std::string own = sub->get_footer();
    if (own.find("Exit codes:") != std::string::npos) continue;
    const auto it = kExitCodes.find(sub->get_name());
    if (it == kExitCodes.end()) continue;
    sub->footer(own.empty() ? it->second : own + "\n" + it->second);
  }
  // Every subcommand: the diagnostics options, applied once the whole line is parsed and
  // before the subcommand runs.
  DiagArgs diag_args;
  for (CLI::App* sub : app.get_subcommands({})) add_diag_options(*sub, diag_args);
  app.parse_complete_callback([&] { diag::configure(diag_settings(diag_args)); });

  int code = kExitOk;
  try {
    if (auto unknown = unknown_subcommand(app, argc, argv)) {
      diag::error("{}\nRun `ground --help` for the subcommands.", *unknown);
      return kExitUsage;
    }
    app.parse(argc, argv);
    code = ctx.exit_code;
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // CLI11 prints "<message>" and a hint; make it name the tool and map to exit 2.
    diag::error("{}\nRun with --help for more information.", e.what());
    code = kExitUsage;
  } catch (const Exit& e) {
    if (e.what()[0] != '\0') diag::error("{}", e.what());
    code = e.code;
  } catch (const ground::ConfigError& e) {
    diag::error("{}", e.what());
    code = kExitUsage;
  } catch (const std::exception& e) {
    diag::error("{}", e.what());
    code = kExitFailure;
  }
  diag::flush();
  return code;
}
