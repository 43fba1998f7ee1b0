// Resume planning after a lost link (PROTOCOL.md 7.7, 8.7): where on the reference the robot
// came to rest, and the rest of the reference re-anchored at it in its new odometry frame.
//
// Pure functions of what the robot last reported, the reference and the timing facts: no
// session, no clock.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>

#include "ground/session/timers.hpp"
#include "ground/trajectory.hpp"
#include "ground/wire.hpp"

namespace ground::detail {

// [m/s^2] the deceleration of the robot's own stops (watchdog, a HELLO while running).
inline constexpr double kFailsafeDecelMps2 = 1.0;

// The controlled point C = A + L (cos theta, sin theta) of a telemetry's pose, with its heading.
Pose2 controlled_pose(const wire::Telemetry& t, double lookahead_m);

// The robot's odometry restarts at each accepted HELLO: where it was in the old frame then,
// about the last pose telemetry showed before the HELLO_ACK (frames arrive in order).
struct PoseBeforeHello {
  double theta = 0;  // [rad] heading in the old odometry frame
  // Its controlled point, when that telemetry is newer than the last trajectory time seen
  // (the robot went on after it, and then stopped along the path).
  std::optional<Pose2> c;
  double ahead_s = 0;  // [s] how much newer
};
// last: the last telemetry (received at last_rx_us); last_traj_rx_us: when the last one showing
// the robot on the reference (ARMED, RUNNING, STOPPING) arrived.
PoseBeforeHello pose_before_hello(const std::optional<wire::Telemetry>& last, Micros last_rx_us,
                                  Micros last_traj_rx_us, double lookahead_m);

// What the session knew of the old run's timing.
struct ResumeTiming {
  double last_traj_time_s = 0;     // [s] the robot's trajectory time last seen on the reference
  Micros last_traj_rx_us = 0;      // when (or START's ACK: then -start_delay)
  Micros lost_at_us = 0;           // when the link was lost
  Micros lost_last_tx_us = 0;      // the last frame sent before that
  Micros reopened_us = 0;          // the first new HELLO
  double last_rtt_ms = 0;          // [ms] last round trip, 0 when none
  std::uint16_t watchdog_ms = 0;   // [ms] the robot's link watchdog
  std::uint32_t samples_sent = 0;  // samples [0, n) of the reference were sent
  std::uint16_t period_ms = 20;    // [ms] sample period
};

struct ResumePlan {
  double t_resume_s = 0;  // [s] where on the old reference the rest starts
  // The rest from there, turned into the new odometry frame, re-anchored at the robot with a
  // speed ramp.
  std::shared_ptr<const Trajectory> rest;
};

// reference: the segment that was streamed; before: pose_before_hello() at the new HELLO_ACK;
// robot_c: the robot's controlled point now (new frame, at rest); ramp_s: the resumed ramp.
//  - With before.c: the reference point nearest to where the robot came to rest, searched from
//    the last trajectory time over at most before.ahead_s (its trajectory time cannot have run
//    faster than real time).
//  - With no news at all since before the loss: the robot went on until its watchdog
//    (watchdog_ms after the last frame sent) or the new HELLO stopped it, whichever came first,
//    then slowed down along the path at kFailsafeDecelMps2 (v / 2 of trajectory time per m/s^2
//    at speed v), unless it ran out of samples first; its heading turned with the path.
//  - Else: the last trajectory time seen.
ResumePlan plan_resume(const std::shared_ptr<const Trajectory>& reference,
                       const PoseBeforeHello& before, const ResumeTiming& timing,
                       const Pose2& robot_c, double ramp_s);

}  // namespace ground::detail
