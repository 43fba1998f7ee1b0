// Trajectories derived from other trajectories or from recorded samples: the rest of a
// reference resumed after a lost link (re-anchored, turned into the robot's new odometry frame),
// what replay re-streams (time-scaled), and the reference a run's analysis reconstructs from its
// setpoints (sampled).
#pragma once

#include <memory>
#include <vector>

#include "ground/trajectory.hpp"
#include "ground/wire.hpp"

namespace ground {

// The rest of `base` from t_resume on, starting again from rest: a time warp
// t_base = t_resume + w(tau) with w' rising along a smoothstep over ramp_s (w'' bounded), then 1,
// and translated so that base's point at t_resume lies at (pose.x, pose.y). pose.theta is not
// used: the robot's heading follows the path by itself (the zero dynamics). ramp_s <= 0: no
// ramp. duration = (base.duration() - t_resume) + ramp_s / 2.
std::shared_ptr<const Trajectory> make_resumed(std::shared_ptr<const Trajectory> base,
                                               double t_resume, double ramp_s, const Pose2& pose);

// base turned by `angle` [rad] about the origin: p' = R p, pdot' = R pdot, pddot' = R pddot,
// psi' = psi + angle.
std::shared_ptr<const Trajectory> make_rotated(std::shared_ptr<const Trajectory> base,
                                               double angle);

// base played `speed` times faster: p(t) = p_b(speed t), pdot = speed pdot_b, pddot = speed^2
// pddot_b.
// @throws ConfigError for speed outside (0, 100].
std::shared_ptr<const Trajectory> make_time_scaled(std::shared_ptr<const Trajectory> base,
                                                   double speed);

// The reference a robot reconstructs from setpoint samples (sample k at k * period_s): cubic
// Hermite on p with pdot, pddot linear between samples — the firmware's interpolation
// (src/firmware/include/firmware/fw_setpoints.h), in double precision. Holds the last sample
// after the end. @throws ConfigError for fewer than 2 samples or period_s <= 0.
std::shared_ptr<const Trajectory> make_sampled(std::vector<wire::Setpoint> samples,
                                               double period_s);

// The firmware's interpolation between two consecutive samples a, b (h = period [s],
// u in [0, 1]): cubic Hermite on p with pdot, its derivative for pdot, pddot linear.
wire::Setpoint interpolate(const wire::Setpoint& a, const wire::Setpoint& b, double h, double u);

}  // namespace ground
