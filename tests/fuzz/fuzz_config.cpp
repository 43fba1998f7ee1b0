// libFuzzer target: the JSON config loaders, from text: jsonconf::parse (bounded nesting,
// duplicate keys, number overflow), then by the first byte one of: the robot
// (RobotConfig::from_json), the gains (GainsConfig::from_json + design_gains), a trajectory
// spec (TrajectorySpec::from_json + make_trajectory, sampled at a few times), a scenario
// (emu::make_scenario on the default robot). Every rejection must be a ConfigError.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "ground/config.hpp"
#include "ground/emu/scenario.hpp"
#include "ground/error.hpp"
#include "ground/gains.hpp"
#include "ground/jsonconf.hpp"
#include "ground/trajectory_spec.hpp"

namespace {

const ground::RobotConfig& default_robot() {
  static const ground::RobotConfig r = ground::RobotConfig::from_json(
      ground::jsonconf::parse(R"({"mass_kg": 1.5})", "default"), "default");
  return r;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    const ground::jsonconf::json j = ground::jsonconf::parse(text, "fuzz.json");
    switch (data[0] % 4) {
      case 0:
        (void)ground::RobotConfig::from_json(j, "fuzz.json").to_json().dump();
        break;
      case 1: {
        const ground::GainsConfig g = ground::GainsConfig::from_json(j, "fuzz.json");
        (void)ground::design_gains(g, &default_robot());
        break;
      }
      case 2: {
        const ground::TrajectorySpec spec = ground::TrajectorySpec::from_json(j, "fuzz.json");
        if (spec.file) break;  // files are the waypoint target's
        const ground::Pose2 anchor{0.1, -0.2, 0.3};
        const auto traj = ground::make_trajectory(spec, &anchor);
        const double d = traj->duration();
        if (!(d >= 0 && d <= ground::kMaxTrajectoryDurationS)) std::abort();
        for (double f : {0.0, 0.25, 0.5, 1.0}) (void)traj->sample(f * d);
        (void)spec.to_json().dump();
        break;
      }
      case 3:
        (void)ground::emu::make_scenario(j, "fuzz", default_robot()).to_json().dump();
        break;
    }
  } catch (const ground::ConfigError&) {
  }
  return 0;
}
