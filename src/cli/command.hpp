// Subcommand registry of the ground CLI: each cmd_*.cpp registers itself with
// GROUND_COMMAND(name, setup), and main.cpp wires every registered command into CLI11.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace ground::cli {

// Process exit codes, documented in the README and `ground --help`.
enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,  // a check the command performs failed (e.g. `ground gains` on bad weights),
                     // or an output file (--csv, --svg, --plot) could not be written
  kExitUsage = 2,    // command line or configuration invalid; nothing was opened or sent
  kExitLink = 3,     // the link could not be opened or was lost
  kExitRobot = 4,    // the robot refused (NACK) or faulted
  kExitLogIncomplete = 5,  // the run completed but its log could not be written whole
  kExitInterrupted = 130   // SIGINT
};

// Shared between main and the subcommand callbacks.
struct Context {
  int exit_code = kExitOk;
  std::vector<std::string> argv;  // the full command line, for run-log headers
};

// setup adds one subcommand to `app`; its callback stores the exit code in ctx.
using Setup = std::function<void(CLI::App& app, Context& ctx)>;

struct Registration {
  std::string name;
  Setup setup;
};

std::vector<Registration>& registry();

struct Registrar {
  Registrar(std::string name, Setup setup) {
    registry().push_back({std::move(name), std::move(setup)});
  }
};

// Thrown by commands for an error that maps to an exit code; main prints what() once.
struct Exit : std::runtime_error {
  Exit(int code, const std::string& message) : std::runtime_error(message), code(code) {}
  int code;
};

}  // namespace ground::cli

#define GROUND_CLI_CONCAT2(a, b) a##b
#define GROUND_CLI_CONCAT(a, b) GROUND_CLI_CONCAT2(a, b)
#define GROUND_COMMAND(name, setup)                                                \
  static const ::ground::cli::Registrar GROUND_CLI_CONCAT(ground_cmd_, __LINE__) { \
    name, setup                                                                    \
  }
