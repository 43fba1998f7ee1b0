// ground: command-line ground station for a two-wheeled robot tracking trajectories with a
// nonlinear H2 law. Subcommands live in cmd_*.cpp, one file each.
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <exception>

#include <fmt/core.h>

#include "command.hpp"
#include "ground/error.hpp"
#include "ground/version.hpp"
#include "options.hpp"

namespace ground::cli {
std::vector<Registration>& registry() {
  static std::vector<Registration> commands;
  return commands;
}
}  // namespace ground::cli

int main(int argc, char** argv) {
  // A file size limit (RLIMIT_FSIZE) is then a write error (EFBIG), reported, not a kill.
  std::signal(SIGXFSZ, SIG_IGN);
  using namespace ground::cli;
  Context ctx;
  ctx.argv.assign(argv, argv + argc);

  CLI::App app{
      "ground: PC ground station for a two-wheeled robot with a nonlinear H2 tracking law"};
  app.set_version_flag("--version", std::string("ground ") + ground::kVersion);
  app.formatter(section_formatter());
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 done, 1 a check failed or an output could not be written, 2 usage or "
      "configuration error (nothing opened or sent), 3 link error or link lost, 4 robot refused "
      "or faulted, 5 run completed but its log is incomplete, 130 interrupted.");

  auto& commands = registry();
  std::sort(commands.begin(), commands.end(),
            [](const Registration& a, const Registration& b) { return a.name < b.name; });
  for (auto& c : commands) c.setup(app, ctx);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // CLI11 prints "<message>" and a hint; make it name the tool and map to exit 2.
    fmt::print(stderr, "ground: error: {}\nRun with --help for more information.\n", e.what());
    return kExitUsage;
  } catch (const Exit& e) {
    if (e.what()[0] != '\0') fmt::print(stderr, "ground: error: {}\n", e.what());
    return e.code;
  } catch (const ground::ConfigError& e) {
    fmt::print(stderr, "ground: error: {}\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    fmt::print(stderr, "ground: error: {}\n", e.what());
    return kExitFailure;
  }
  return ctx.exit_code;
}
