// A path in time (internal to ground_core): the smoothstep speed profile s(t) and the trajectory
// that travels a path (path.hpp) with it, placed in the world by a rigid transform. The formulas
// are in trajectory_spec.hpp's header comment.
#pragma once

#include <memory>
#include <string>

#include "ground/trajectory.hpp"
#include "path.hpp"

namespace ground::detail {

// s(t) over a path of length S: smoothstep ramp up over T_r = 1.5 V / a, cruise at V, ramp down;
// a path shorter than V T_r is run with the lower peak speed sqrt(S a / 1.5) and no cruise.
class SpeedProfile {
 public:
  SpeedProfile() = default;
  // length [m], speed V [m/s], accel a [m/s^2]; length <= 0: at rest, duration 0.
  SpeedProfile(double length, double speed, double accel);

  double duration() const { return 2.0 * ramp_ + cruise_; }  // [s]
  double peak_speed() const { return v_; }                   // [m/s]

  // s [m], sdot [m/s], sddot [m/s^2] at t [s]; at rest at 0 before t = 0 and at S after the end.
  void eval(double t, double& s, double& sd, double& sdd) const;

 private:
  double length_ = 0;  // [m]
  double v_ = 0;       // [m/s]
  double ramp_ = 0;    // [s]
  double cruise_ = 0;  // [s]
};

// `path` travelled with SpeedProfile(laps * length, speed, accel) (periodic: lap after lap;
// otherwise once, laps ignored), mapped by world = Rot(frame.theta) own + (frame.x, frame.y).
// describe() is `description` followed by the length, duration and peak speed.
class PathTrajectory final : public Trajectory {
 public:
  PathTrajectory(std::shared_ptr<const Path> path, double laps, bool periodic, double speed,
                 double accel, const Pose2& frame, std::string description);

  double duration() const override { return profile_.duration(); }
  double length() const override { return total_; }
  std::string describe() const override { return description_; }
  RefSample sample(double t) const override;

 private:
  std::shared_ptr<const Path> path_;
  bool periodic_;
  Eigen::Matrix2d rot_;
  Eigen::Vector2d offset_;
  double theta_;
  double total_ = 0;
  SpeedProfile profile_;
  std::string description_;
};

}  // namespace ground::detail
