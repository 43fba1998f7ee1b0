// `ground replay LOG --to PORT [--speed X]`: what the ground sent in a recorded run, recovered
// from the log's TX records with the same codec, to send again through the live session.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "ground/config.hpp"
#include "ground/runlog.hpp"
#include "ground/trajectory.hpp"
#include "ground/wire.hpp"

namespace ground::cli::replay {

struct RecordedCommands {
  std::optional<wire::SetParams> params;  // the last SET_PARAMS sent
  std::optional<wire::SetGains> gains;    // the last SET_GAINS sent
  // The reference of the first segment: sample k at k * period_ms.
  std::vector<wire::Setpoint> samples;
  std::uint16_t period_ms = 0;  // [ms]
  bool complete = false;        // samples 0..n-1 all sent and the last one flagged END
  std::size_t missing = 0;      // indices below the highest one sent that were never sent
  unsigned segments = 0;        // START count (more than 1 after a resume)
  std::optional<std::uint16_t> start_delay_ms;  // of the first START [ms]
  std::optional<double> stop_decel_mps2;        // of the first STOP [m/s^2]
};

// Decodes every TX record of the log in `data` (a whole file; `name` for errors).
// @throws ConfigError as runlog::Parser.
RecordedCommands recorded_commands(std::span<const std::uint8_t> data, const std::string& name);
// The same, streamed from a parser whose header was read.
RecordedCommands recorded_commands(runlog::Parser& parser);

// What makes a recording unusable for re-streaming, or "" when it is usable: no SET_PARAMS,
// no SET_GAINS, no setpoints, or a reference not streamed to its end.
std::string restream_problem(const RecordedCommands& rec);

// Checks a re-streamed reference (recorded setpoints, time-scaled) against the robot's speed,
// acceleration and yaw-rate limits, sampling every millisecond. The yaw rate counts only where
// the reference moves at 10 mm/s or more (scaled by the speed factor): nearer rest it is
// quantisation noise of the recorded samples (their velocity and acceleration LSBs), not motion.
// The look-ahead condition |kappa| L < 1 is a property of the path, which --speed does not
// change; it was checked when the run was made (and kappa from quantised samples near rest
// would be noise too). @throws ConfigError naming the limit, the peak, its time and `source`.
void check_restream_limits(const Trajectory& traj, double speed_factor, const RobotConfig& robot,
                           const std::string& source);

// --speed: a factor in (0, 100], or "max" (nullopt). @throws ConfigError naming --speed,
// the value and the allowed range.
std::optional<double> parse_speed(const std::string& text);

}  // namespace ground::cli::replay
