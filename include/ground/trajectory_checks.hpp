// Checks of a reference trajectory: its peaks, and whether a robot can follow it.
#pragma once

#include <string>

#include "ground/config.hpp"
#include "ground/trajectory.hpp"

namespace ground {

// Peaks of a trajectory, sampled every dt (and at the end).
struct TrajectoryStats {
  double duration_s = 0;
  double length_m = 0;
  double peak_speed_mps = 0, peak_speed_t_s = 0;
  double peak_accel_mps2 = 0, peak_accel_t_s = 0;
  double peak_yaw_rate_radps = 0, peak_yaw_rate_t_s = 0;
  double peak_curvature_1pm = 0, peak_curvature_t_s = 0;  // |kappa| where speed > 1 mm/s
};
TrajectoryStats analyse(const Trajectory& traj, double dt_s = 1e-3);

// Checks the reference against the robot's limits (limits.max_speed_mps, max_accel_mps2,
// max_yaw_rate_radps) and the look-ahead condition |kappa| L < 1 (the heading's zero dynamics
// need it, DESIGN.md section 3), sampling every millisecond.
// @throws ConfigError "trajectory exceeds <limit>: peak <what> <value> at t = <t> s (limit
//         <value> in <robot_source>)"
void check_limits(const Trajectory& traj, const RobotConfig& robot,
                  const std::string& robot_source = "robot config");

}  // namespace ground
