#include "resolve.hpp"

#include <filesystem>

#include "ground/gains.hpp"

#ifndef GROUND_CONFIG_DIR
#define GROUND_CONFIG_DIR "config"
#endif

namespace ground::cli {

std::string find_config(const std::string& path) {
  if (std::filesystem::exists(path)) return path;
  const std::filesystem::path p(path);
  // "config/robot.json" -> <source>/config/robot.json; "gains.json" -> <source>/config/gains.json
  std::filesystem::path rel = p;
  if (!p.empty() && p.begin()->string() == "config") rel = p.lexically_relative("config");
  const std::filesystem::path alt = std::filesystem::path(GROUND_CONFIG_DIR) / rel;
  if (p.is_relative() && std::filesystem::exists(alt)) return alt.string();
  return path;  // let the loader name the missing file
}

std::string scenario_path(const std::string& name_or_file) {
  if (name_or_file.find('/') != std::string::npos || name_or_file.ends_with(".json")) {
    return name_or_file;
  }
  return find_config("config/scenarios/" + name_or_file + ".json");
}

emu::Scenario resolve_scenario(const std::string& name_or_file, const RobotConfig& robot,
                               std::optional<std::uint64_t> seed) {
  emu::Scenario s = emu::load_scenario(scenario_path(name_or_file), name_or_file, robot);
  if (seed) s.seed = *seed;
  return s;
}

RobotSetup load_robot_setup(const RobotArgs& args) {
  RobotSetup s;
  s.robot_path = find_config(args.robot_file);
  s.gains_path = find_config(args.gains_file);
  s.robot = RobotConfig::load(s.robot_path);
  s.gains = GainsConfig::load(s.gains_path);
  if (!args.controller.empty()) {
    s.gains.controller = args.controller == "h2" ? Controller::kH2 : Controller::kKanayamaPi;
  }
  require_valid(design_gains(s.gains, &s.robot), s.gains_path);
  return s;
}

}  // namespace ground::cli
