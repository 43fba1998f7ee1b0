// Trajectories derived from other trajectories or from recorded samples: what replay
// re-streams and the reference a run's analysis reconstructs from its setpoints.
// (The resumed reference after a link loss is make_resumed() in trajectory.hpp.)
#pragma once

#include <memory>
#include <vector>

#include "ground/trajectory.hpp"
#include "ground/wire.hpp"

namespace ground {

// base played `speed` times faster: p(t) = p_b(speed t), pdot = speed pdot_b, pddot = speed^2 pddot_b.
// @throws ConfigError for speed outside (0, 100].
std::shared_ptr<const Trajectory> make_time_scaled(std::shared_ptr<const Trajectory> base, double speed);

// The reference a robot reconstructs from setpoint samples (sample k at k * period_s): cubic
// Hermite on p with pdot, pddot linear between samples — the firmware's interpolation
// (src/firmware/include/firmware/fw_setpoints.h), in double precision. Holds the last sample
// after the end. @throws ConfigError for fewer than 2 samples or period_s <= 0.
std::shared_ptr<const Trajectory> make_sampled(std::vector<wire::Setpoint> samples, double period_s);

// The firmware's interpolation between two consecutive samples a, b (h = period [s],
// u in [0, 1]): cubic Hermite on p with pdot, its derivative for pdot, pddot linear.
wire::Setpoint interpolate(const wire::Setpoint& a, const wire::Setpoint& b, double h, double u);

}  // namespace ground
