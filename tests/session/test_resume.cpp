// Resume planning (include/ground/session/resume.hpp) on its own: where on the reference the
// robot came to rest after a lost link, and the rest of the reference re-anchored at it in its
// new odometry frame.
#include <gtest/gtest.h>

#include <cmath>

#include "ground/session/resume.hpp"
#include "test_parts_support.hpp"

using namespace ground;
using namespace ground::detail;
using ground::test::straight;

namespace {

constexpr Micros kSec = 1'000'000;

wire::Telemetry pose(double x, double y, double theta) {
  wire::Telemetry t;
  t.x = x;
  t.y = y;
  t.theta = theta;
  return t;
}

// Seen last at trajectory time 2 s at 10 s, lost at 10.5 s, the last frame sent at 10.4 s, a
// 500 ms watchdog, reopened at 12 s, no round trip measured, samples 0..199 sent (up to
// 199 * 0.02 = 3.98 s).
ResumeTiming no_news_since_the_loss() {
  ResumeTiming timing;
  timing.last_traj_time_s = 2.0;
  timing.last_traj_rx_us = 10 * kSec;
  timing.lost_at_us = 10'500'000;
  timing.lost_last_tx_us = 10'400'000;
  timing.reopened_us = 12 * kSec;
  timing.watchdog_ms = 500;
  timing.samples_sent = 200;
  timing.period_ms = 20;
  return timing;
}

}  // namespace

TEST(ControlledPose, IsLAheadOfTheAxle) {
  // A = (1, 2) heading pi/2, L = 0.1: C = (1 + 0.1 cos, 2 + 0.1 sin) = (1, 2.1).
  const Pose2 c = controlled_pose(pose(1.0, 2.0, M_PI / 2), 0.1);
  EXPECT_NEAR(c.x, 1.0, 1e-12);
  EXPECT_NEAR(c.y, 2.1, 1e-12);
  EXPECT_EQ(c.theta, M_PI / 2);
}

TEST(PoseBeforeHello, OnlyATelemetryNewerThanTheLastTrajectoryTimeGivesAPoint) {
  // No telemetry at all: heading 0, no point.
  PoseBeforeHello b = pose_before_hello(std::nullopt, 0, 0, 0.1);
  EXPECT_EQ(b.theta, 0.0);
  EXPECT_FALSE(b.c);
  // The last telemetry is the one that showed the trajectory time: the heading only.
  b = pose_before_hello(pose(1.0, 2.0, 0.5), 3 * kSec, 3 * kSec, 0.1);
  EXPECT_EQ(b.theta, 0.5);
  EXPECT_FALSE(b.c);
  // 1.5 s newer (the robot went on, then stopped): its controlled point and how much newer.
  b = pose_before_hello(pose(1.0, 2.0, 0.0), 4'500'000, 3 * kSec, 0.1);
  ASSERT_TRUE(b.c);
  EXPECT_NEAR(b.c->x, 1.1, 1e-12);
  EXPECT_NEAR(b.c->y, 2.0, 1e-12);
  EXPECT_NEAR(b.ahead_s, 1.5, 1e-12);
}

TEST(PlanResume, FromTheLastTrajectoryTimeSeen) {
  // 10 s at 0.2 m/s; the robot was seen at trajectory time 4 s after the loss (telemetry came
  // after it), at rest in the new frame at C = (0.3, -0.2).
  ResumeTiming timing;
  timing.last_traj_time_s = 4.0;
  timing.last_traj_rx_us = 11 * kSec;
  timing.lost_at_us = 10 * kSec;
  const Pose2 robot{0.3, -0.2, 0.0};
  const ResumePlan plan = plan_resume(straight(10.0, 0.2), PoseBeforeHello{}, timing, robot, 1.0);
  EXPECT_EQ(plan.t_resume_s, 4.0);
  // The rest: 10 - 4 = 6 s, plus half the 1 s ramp; it starts at the robot.
  EXPECT_NEAR(plan.rest->duration(), 6.5, 1e-9);
  EXPECT_NEAR(plan.rest->sample(0.0).p.x(), 0.3, 1e-12);
  EXPECT_NEAR(plan.rest->sample(0.0).p.y(), -0.2, 1e-12);
  // Unturned (heading 0 at the HELLO): after the ramp it runs along +x at 0.2 m/s.
  EXPECT_NEAR(plan.rest->sample(2.0).v.x(), 0.2, 1e-9);
  EXPECT_NEAR(plan.rest->sample(2.0).v.y(), 0.0, 1e-9);
}

TEST(PlanResume, AtThePointNearestWhereTheRobotCameToRest) {
  ResumeTiming timing;
  timing.last_traj_time_s = 2.0;  // p = (0.4, 0)
  PoseBeforeHello before;
  before.c = Pose2{0.5, 0.03, 0.0};  // nearest reference point: x = 0.5 at t = 2.5 s
  before.ahead_s = 1.0;              // searched over [2, 3] s
  const Pose2 robot{0, 0, 0};
  ResumePlan plan = plan_resume(straight(10.0, 0.2), before, timing, robot, 1.0);
  EXPECT_NEAR(plan.t_resume_s, 2.5, 1e-9);
  // Its trajectory time cannot have run faster than real time: 0.2 s newer bounds it at 2.2 s.
  before.ahead_s = 0.2;
  plan = plan_resume(straight(10.0, 0.2), before, timing, robot, 1.0);
  EXPECT_NEAR(plan.t_resume_s, 2.2, 1e-9);
}

TEST(PlanResume, WithNoNewsSinceTheLossTheRobotWentOnUntilItsWatchdog) {
  // The robot tracked until min(10.4 + 0.5, 12) = 10.9 s, 0.9 s more, to 2.9 s; then it slowed
  // down from 0.2 m/s at 1 m/s^2, 0.2 / 2 = 0.1 s more of trajectory time: 3.0 s.
  ResumeTiming timing = no_news_since_the_loss();
  const Pose2 robot{0, 0, 0};
  ResumePlan plan = plan_resume(straight(10.0, 0.2), PoseBeforeHello{}, timing, robot, 1.0);
  EXPECT_NEAR(plan.t_resume_s, 3.0, 1e-9);
  // Half a round trip later (the HELLO took that long to stop it): 40 ms more.
  timing.last_rtt_ms = 80;
  plan = plan_resume(straight(10.0, 0.2), PoseBeforeHello{}, timing, robot, 1.0);
  EXPECT_NEAR(plan.t_resume_s, 3.04, 1e-9);
  // Unless it ran out of samples first: 140 sent end at 139 * 0.02 = 2.78 s.
  timing.samples_sent = 140;
  plan = plan_resume(straight(10.0, 0.2), PoseBeforeHello{}, timing, robot, 1.0);
  EXPECT_NEAR(plan.t_resume_s, 2.78, 1e-9);
}

TEST(PlanResume, TheRestIsTurnedIntoTheNewOdometryFrame) {
  // The new frame's origin is the robot's pose at the HELLO, heading pi/2 in the old one: the
  // rest, along +x in the old frame, runs along -y in the new one.
  ResumeTiming timing;
  timing.last_traj_time_s = 4.0;
  timing.last_traj_rx_us = 11 * kSec;
  timing.lost_at_us = 10 * kSec;
  PoseBeforeHello before;
  before.theta = M_PI / 2;
  const ResumePlan plan = plan_resume(straight(10.0, 0.2), before, timing, Pose2{}, 1.0);
  EXPECT_NEAR(plan.rest->sample(2.0).v.x(), 0.0, 1e-9);
  EXPECT_NEAR(plan.rest->sample(2.0).v.y(), -0.2, 1e-9);
}

TEST(PlanResume, WithNoNewsTheHeadingTurnedWithThePath) {
  // The path's heading turns at 0.1 rad/s; the robot went on from 2 s to 3 s (as above): it
  // turned by 0.1 rad more than its heading at the HELLO showed (0.3 rad), 0.4 in all. The rest
  // starts with the path's heading at 3 s (0.3 rad) turned back by 0.4: -0.1 rad.
  ResumeTiming timing = no_news_since_the_loss();
  PoseBeforeHello before;
  before.theta = 0.3;
  const ResumePlan plan = plan_resume(straight(10.0, 0.2, 0.1), before, timing, Pose2{}, 1.0);
  EXPECT_NEAR(plan.t_resume_s, 3.0, 1e-9);
  EXPECT_NEAR(plan.rest->sample(0.0).psi, 0.3 - 0.4, 1e-9);
}
