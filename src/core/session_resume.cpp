#include <algorithm>
#include <cmath>

#include "ground/derived_trajectory.hpp"
#include "ground/metrics.hpp"
#include "ground/session/resume.hpp"

namespace ground::detail {

Pose2 controlled_pose(const wire::Telemetry& t, double lookahead_m) {
  const Eigen::Vector2d c = controlled_point(t.x, t.y, t.theta, lookahead_m);
  return {c.x(), c.y(), t.theta};
}

PoseBeforeHello pose_before_hello(const std::optional<wire::Telemetry>& last, Micros last_rx_us,
                                  Micros last_traj_rx_us, double lookahead_m) {
  PoseBeforeHello out;
  out.theta = last ? last->theta : 0.0;
  if (last && last_rx_us > last_traj_rx_us) {
    out.c = controlled_pose(*last, lookahead_m);
    out.ahead_s = static_cast<double>(last_rx_us - last_traj_rx_us) / 1e6;
  }
  return out;
}

ResumePlan plan_resume(const std::shared_ptr<const Trajectory>& reference,
                       const PoseBeforeHello& before, const ResumeTiming& timing,
                       const Pose2& robot_c, double ramp_s) {
  const Trajectory& seg = *reference;
  double theta = before.theta;  // the new odometry frame's heading in the old one [rad]
  double t_resume = std::clamp(timing.last_traj_time_s, 0.0, seg.duration());
  if (before.c) {
    // The robot went on (and then stopped along the path) after the last trajectory time the
    // session saw: resume at the reference point nearest to where it came to rest.
    const double end = std::min(seg.duration(), t_resume + before.ahead_s);
    const Eigen::Vector2d at(before.c->x, before.c->y);
    double best = (seg.sample(t_resume).p - at).norm();
    for (double t = t_resume + 0.01; t <= end; t += 0.01) {
      const double d = (seg.sample(t).p - at).norm();
      if (d < best) {
        best = d;
        t_resume = t;
      }
    }
  } else if (timing.last_traj_rx_us <= timing.lost_at_us) {
    // No news at all from the robot since before the loss (a downlink outage, say). It went on
    // tracking until its watchdog or the first new HELLO stopped it, and then slowed down along
    // the path (PROTOCOL.md 8.7) -- unless it ran out of samples first (the credit seen last
    // bounds what was sent), where an underrun holds the last one. Its heading turned with the
    // path meanwhile. (Taking the last trajectory time seen, the robot drove the stretch again,
    // shifted: 12 cm off after a 1.5 s downlink outage.)
    const double half_rtt_us = timing.last_rtt_ms * 500.0;
    const Micros stop_at =
        std::min(timing.lost_last_tx_us + Micros{timing.watchdog_ms} * 1000, timing.reopened_us) +
        static_cast<Micros>(half_rtt_us);
    const double t_seen = t_resume;
    double t =
        t_seen + std::max<double>(0.0, static_cast<double>(stop_at - timing.last_traj_rx_us) / 1e6);
    t = std::min(t, seg.duration());
    t += seg.sample(t).speed / (2.0 * kFailsafeDecelMps2);
    const double last_held =
        timing.samples_sent > 0 ? (timing.samples_sent - 1) * (timing.period_ms / 1000.0) : 0.0;
    t_resume = std::clamp(std::min(t, last_held), t_seen, seg.duration());
    theta += std::remainder(seg.sample(t_resume).psi - seg.sample(t_seen).psi, 2.0 * M_PI);
  }
  // The rest of the reference is in the old odometry frame; the new one (origin at the robot's
  // pose at the HELLO) is turned by the robot's heading then. Rotate the rest into it;
  // make_resumed translates it onto the robot. (Translated only, the rest of a circle resumed
  // half way round was driven turned by pi, ending 1-2 m from where it should.)
  std::shared_ptr<const Trajectory> rest = reference;
  if (theta != 0.0) rest = make_rotated(reference, -theta);
  return {t_resume, make_resumed(rest, t_resume, ramp_s, robot_c)};
}

}  // namespace ground::detail
