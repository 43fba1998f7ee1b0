// Config files and scenario names, resolved one way for every subcommand.
//
// The config search: each file (robot.json, gains.json, scenarios/NAME.json) is taken from the
// first of these directories that holds it:
//
//   1. --config-dir DIR         (must be a directory when given)
//   2. $GROUND_CONFIG_DIR       (must be a directory when set and not empty)
//   3. ./config                 (relative to the working directory)
//   4. $XDG_CONFIG_HOME/ground  (~/.config/ground when XDG_CONFIG_HOME is unset or relative)
//   5. /etc/ground
//   6. <prefix>/share/ground    (the install prefix, found from the running executable's path:
//                                /usr/bin/ground -> /usr/share/ground)
//
// Every directory has the layout of the repository's config/. Nothing of the source tree is
// compiled in: a build-tree binary run outside the checkout finds only what the search finds.
// `ground config` prints each file as found and the directory it came from.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ground/config.hpp"
#include "ground/emu/scenario.hpp"
#include "options.hpp"

namespace ground::cli {

// --config-dir DIR, the process's (one subcommand runs per process); options.cpp binds it.
std::string& config_dir_option();

// One directory of the search, in order.
struct ConfigDir {
  std::string origin;   // "--config-dir", "$GROUND_CONFIG_DIR", "./config", ...
  std::string dir;      // "" when not given or not set
  bool exists = false;  // a directory
};
// The search as it stands (environment, working directory, executable's path).
// @throws ConfigError when --config-dir or $GROUND_CONFIG_DIR names no directory.
std::vector<ConfigDir> config_search();

struct FoundConfig {
  std::string path;    // ./config's files relative ("config/robot.json"), as given otherwise
  std::string origin;  // ConfigDir::origin of the directory it came from
};
// `name` ("robot.json", "scenarios/lossy.json") in the first directory that holds it.
std::optional<FoundConfig> find_in_search(const std::string& name);
// The same against a search already made.
std::optional<FoundConfig> find_in_search(const std::string& name,
                                          const std::vector<ConfigDir>& search);

// The file to load for an option whose default is `name`:
//   - given "" (not on the command line): `name` from the search;
//   - given a path that exists: that path;
//   - given a relative path that does not exist: looked up in the search ("robot.json" and
//     "config/robot.json" both name robot.json there), else returned as given for the loader
//     to name the missing file.
// @throws ConfigError when `given` is "" and no directory of the search holds `name`.
std::string find_config(const std::string& given, const std::string& name);

// --scenario: a JSON file as given (it contains '/' or ends in .json), or a name looked up as
// scenarios/NAME.json in the search ("lossy": ./config/scenarios/lossy.json, ...).
// @throws ConfigError for a name no directory holds, listing the names found.
std::string scenario_path(const std::string& name_or_file);
// The scenario names the search finds (each directory's scenarios/*.json), sorted, once each.
std::vector<std::string> scenario_names();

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

// --port auto: the one serial port `ground ports` finds; other specs are returned as given.
// @throws ConfigError when there is none or several (listing them): nothing is opened.
std::string resolve_port(const std::string& spec);

}  // namespace ground::cli
