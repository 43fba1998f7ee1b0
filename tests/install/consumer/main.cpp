// Uses the installed ground::robotlink (the C99 codec) and ground::core (a trajectory) and
// prints what a test can check: the CRC check value and a circle's duration.
#include <cstdint>
#include <cstdio>

#include "ground/trajectory_checks.hpp"
#include "ground/trajectory_spec.hpp"
#include "ground/version.hpp"
#include "robotlink/crc16.h"

int main() {
  const char digits[] = "123456789";
  const std::uint16_t crc = rl_crc16(reinterpret_cast<const std::uint8_t*>(digits), 9);
  ground::TrajectorySpec spec = ground::TrajectorySpec::from_json(
      ground::jsonconf::json{{"kind", "circle"}, {"radius_m", 0.5}}, "consumer");
  const auto traj = ground::make_trajectory(spec, nullptr);
  const ground::TrajectoryStats st = ground::analyse(*traj);
  std::printf("ground %s crc 0x%04X duration %.3f s\n", ground::kVersion, crc, st.duration_s);
  return crc == RL_CRC16_CHECK ? 0 : 1;
}
