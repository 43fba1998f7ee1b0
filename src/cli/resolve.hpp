// Config files and scenario names given on the command line, resolved one way for every
// subcommand, so that each works from any directory: a name that is not where it was given is
// looked for in the source tree's config/.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "ground/config.hpp"
#include "ground/emu/scenario.hpp"
#include "options.hpp"

namespace ground::cli {

// Where a config file named on the command line (or its default) is: as given if it exists;
// else, for a relative path, under the source tree's config/ if it is there
// ("config/robot.json" and "robot.json" both name <source>/config/robot.json); else as given,
// for the loader to name the missing file.
std::string find_config(const std::string& path);

// --scenario: the path of a JSON file as given (it contains '/' or ends in .json), or a name
// in config/scenarios/ found with find_config ("lossy": config/scenarios/lossy.json).
std::string scenario_path(const std::string& name_or_file);

// The scenario --scenario names, against the robot model, with --seed (when given) for its
// seed. @throws ConfigError naming the file.
emu::Scenario resolve_scenario(const std::string& name_or_file, const RobotConfig& robot,
                               std::optional<std::uint64_t> seed = std::nullopt);

// --robot and --gains, found and loaded, with --controller applied, the gains checked against
// the robot. @throws ConfigError naming the file and the failed check.
struct RobotSetup {
  std::string robot_path, gains_path;  // as found
  RobotConfig robot;
  GainsConfig gains;
};
RobotSetup load_robot_setup(const RobotArgs& args);

}  // namespace ground::cli
