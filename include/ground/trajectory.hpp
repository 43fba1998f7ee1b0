// The reference trajectory of the controlled point C: the interface every generator and every
// derived trajectory implements (what the session streams and the analysis compares against).
// The generators and their specification are in trajectory_spec.hpp, the checks against a
// robot's limits in trajectory_checks.hpp, trajectories made from others in
// derived_trajectory.hpp.
#pragma once

#include <Eigen/Core>

#include <string>

namespace ground {

// A planar pose: a point and a heading.
struct Pose2 {
  double x = 0;      // [m]
  double y = 0;      // [m]
  double theta = 0;  // [rad]
};

// One sample of the reference of the controlled point.
struct RefSample {
  Eigen::Vector2d p{0, 0};  // [m] p_r
  Eigen::Vector2d v{0, 0};  // [m/s] pdot_r
  Eigen::Vector2d a{0, 0};  // [m/s^2] pddot_r
  double psi = 0;           // [rad] heading of pdot_r in (-pi, pi] (the path tangent, also at rest)
  double speed = 0;         // [m/s] |pdot_r|
  double omega = 0;         // [rad/s] dpsi/dt = kappa * speed
};

class Trajectory {
 public:
  virtual ~Trajectory() = default;
  // [s] the reference is at rest at its end from then on.
  virtual double duration() const = 0;
  // The reference at trajectory time t [s]; t <= 0 gives the start, t >= duration() the end.
  virtual RefSample sample(double t) const = 0;
  // [m] distance travelled along the path over the whole trajectory.
  virtual double length() const = 0;
  // One line: kind and the parameters in effect ("circle: radius 0.5 m, ccw, 1 lap, ...").
  virtual std::string describe() const = 0;
};

}  // namespace ground
