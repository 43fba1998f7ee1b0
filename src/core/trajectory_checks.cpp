// Checks of a reference trajectory: its peaks (analyse) and a robot's limits (check_limits).
#include "ground/trajectory_checks.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "ground/error.hpp"

namespace ground {

TrajectoryStats analyse(const Trajectory& traj, double dt) {
  TrajectoryStats st;
  st.duration_s = traj.duration();
  st.length_m = traj.length();
  const double end = traj.duration();
  const long n = std::max(1L, static_cast<long>(std::ceil(end / dt - 1e-9)));
  for (long i = 0; i <= n; ++i) {
    const double t = std::min(end, static_cast<double>(i) * dt);
    const RefSample r = traj.sample(t);
    const double speed = r.v.norm();
    const double acc = r.a.norm();
    const double yaw = std::fabs(r.omega);
    // A new peak must beat the old one by more than rounding, so that a plateau (cruise) is
    // reported where it starts.
    auto peak = [t](double value, double& best, double& when) {
      if (value > best * (1.0 + 1e-9) + 1e-15) {
        best = value;
        when = t;
      }
    };
    peak(speed, st.peak_speed_mps, st.peak_speed_t_s);
    peak(acc, st.peak_accel_mps2, st.peak_accel_t_s);
    peak(yaw, st.peak_yaw_rate_radps, st.peak_yaw_rate_t_s);
    if (speed > 1e-3) peak(yaw / speed, st.peak_curvature_1pm, st.peak_curvature_t_s);
  }
  return st;
}

void check_limits(const Trajectory& traj, const RobotConfig& robot, const std::string& src) {
  const TrajectoryStats st = analyse(traj, 1e-3);
  const RobotLimits& l = robot.limits;
  auto over = [](double value, double limit) { return value > limit * (1.0 + 1e-9); };
  if (over(st.peak_speed_mps, l.max_speed_mps)) {
    throw ConfigError(
        fmt::format("trajectory exceeds limits.max_speed_mps: peak speed {:.4g} m/s at "
                    "t = {:.3f} s (limit {} m/s in {})",
                    st.peak_speed_mps, st.peak_speed_t_s, l.max_speed_mps, src));
  }
  if (over(st.peak_accel_mps2, l.max_accel_mps2)) {
    throw ConfigError(
        fmt::format("trajectory exceeds limits.max_accel_mps2: peak acceleration "
                    "{:.4g} m/s^2 at t = {:.3f} s (limit {} m/s^2 in {})",
                    st.peak_accel_mps2, st.peak_accel_t_s, l.max_accel_mps2, src));
  }
  if (over(st.peak_yaw_rate_radps, l.max_yaw_rate_radps)) {
    throw ConfigError(
        fmt::format("trajectory exceeds limits.max_yaw_rate_radps: peak yaw rate "
                    "{:.4g} rad/s at t = {:.3f} s (limit {} rad/s in {})",
                    st.peak_yaw_rate_radps, st.peak_yaw_rate_t_s, l.max_yaw_rate_radps, src));
  }
  const double kl = st.peak_curvature_1pm * robot.lookahead_m;
  if (!(kl < 1.0)) {
    throw ConfigError(fmt::format(
        "trajectory too curved for lookahead_m = {} m in {}: peak curvature {:.4g} 1/m at t = "
        "{:.3f} s gives |kappa| L = {:.3g}, which must be < 1 (the heading's zero dynamics need "
        "a radius of curvature above L)",
        robot.lookahead_m, src, st.peak_curvature_1pm, st.peak_curvature_t_s, kl));
  }
}

}  // namespace ground
