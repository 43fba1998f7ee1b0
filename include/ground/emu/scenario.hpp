// Emulator scenarios (config/scenarios/*.json): how the simulated robot, its sensors and its
// link differ from the model the firmware is told (config/robot.json).
//
//   {
//     "description": "...",
//     "seed": 1,                                  // every random draw derives from it
//     "plant": { PlantDeviations (plant.hpp) },   // optional: mass_scale, coulomb_friction_nm, ...
//     "encoder_cpr": 2048,                        // optional: counts per wheel rev (default: robot's)
//     "ins": { InsParams (sensors.hpp) },         // optional: noise, bias, drift
//     "uplink": { LinkImpairments },              // ground -> robot, optional
//     "downlink": { LinkImpairments },            // robot -> ground, optional
//     "start_pose": [x_m, y_m, theta_rad]         // optional: true start of the axle midpoint
//   }
// Every field is validated (jsonconf): unknown fields, wrong types and out-of-range values
// are errors naming the file and the field.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "ground/config.hpp"
#include "ground/emu/channel.hpp"
#include "ground/plant.hpp"
#include "ground/sensors.hpp"
#include "ground/trajectory.hpp"

namespace ground::emu {

struct ScenarioFile {
  std::string description;
  std::uint64_t seed = 1;
  PlantDeviations plant;
  std::optional<std::uint32_t> encoder_cpr;
  InsParams ins;
  LinkImpairments uplink, downlink;
  Eigen::Vector3d start_pose{0, 0, 0};  // [m, m, rad]

  static const jsonconf::Table<ScenarioFile>& table();
};

struct Scenario {
  std::string name;          // "nominal", "reference", or the file's path
  ScenarioFile file;         // as written
  PlantParams plant;         // the true plant: file.plant applied to the robot model
  std::uint32_t encoder_cpr = 0;  // [counts/rev] true encoder resolution
  InsParams ins;
  LinkImpairments uplink, downlink;
  Pose2 start;               // true initial pose of A
  std::uint64_t seed = 1;

  nlohmann::json to_json() const;  // for run-log headers
};

// Builds a scenario from a file against the robot model. @throws ConfigError naming the file.
Scenario load_scenario(const std::string& path, const std::string& name, const RobotConfig& robot);
// The same from JSON already read (tests, generated scenarios).
Scenario make_scenario(const nlohmann::json& j, const std::string& name, const RobotConfig& robot);
// The ideal scenario: plant = model, perfect sensors (robot's encoder resolution), ideal link.
Scenario ideal_scenario(const RobotConfig& robot, std::uint64_t seed = 1);

}  // namespace ground::emu
