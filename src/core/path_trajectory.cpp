// The smoothstep speed profile and a path travelled with it (path_trajectory.hpp).
#include "path_trajectory.hpp"

#include <fmt/format.h>

#include <cmath>
#include <utility>

namespace ground::detail {

SpeedProfile::SpeedProfile(double length, double speed, double accel) : length_(length), v_(speed) {
  if (length <= 0) {
    v_ = 0;
    return;
  }
  ramp_ = 1.5 * v_ / accel;
  if (length < v_ * ramp_) {
    // Too short to reach V: the two ramps meet; S = V T_r = 1.5 V^2 / a.
    v_ = std::sqrt(length * accel / 1.5);
    ramp_ = 1.5 * v_ / accel;
    cruise_ = 0;
  } else {
    cruise_ = (length - v_ * ramp_) / v_;
  }
}

void SpeedProfile::eval(double t, double& s, double& sd, double& sdd) const {
  const double end = duration();
  if (t <= 0 || end <= 0) {
    s = sd = sdd = 0;
    return;
  }
  if (t >= end) {
    s = length_;
    sd = sdd = 0;
    return;
  }
  if (t < ramp_) {
    const double x = t / ramp_;
    s = v_ * ramp_ * (x * x * x - 0.5 * x * x * x * x);
    sd = v_ * x * x * (3.0 - 2.0 * x);
    sdd = v_ / ramp_ * 6.0 * x * (1.0 - x);
  } else if (t < ramp_ + cruise_) {
    s = 0.5 * v_ * ramp_ + v_ * (t - ramp_);
    sd = v_;
    sdd = 0;
  } else {
    const double y = (end - t) / ramp_;
    s = length_ - v_ * ramp_ * (y * y * y - 0.5 * y * y * y * y);
    sd = v_ * y * y * (3.0 - 2.0 * y);
    sdd = -v_ / ramp_ * 6.0 * y * (1.0 - y);
  }
}

PathTrajectory::PathTrajectory(std::shared_ptr<const Path> path, double laps, bool periodic,
                               double speed, double accel, const Pose2& frame,
                               std::string description)
    : path_(std::move(path)),
      periodic_(periodic),
      rot_(rotation(frame.theta)),
      offset_(frame.x, frame.y),
      theta_(frame.theta) {
  total_ = periodic_ ? laps * path_->length() : path_->length();
  profile_ = SpeedProfile(total_, speed, accel);
  description_ = description + fmt::format(", {:.4g} m in {:.4g} s, peak speed {:.4g} m/s", total_,
                                           profile_.duration(), profile_.peak_speed());
}

RefSample PathTrajectory::sample(double t) const {
  double s = 0, sd = 0, sdd = 0;
  profile_.eval(t, s, sd, sdd);
  const double lap = path_->length();
  if (periodic_ && lap > 0) {
    s -= std::floor(s / lap) * lap;
    if (s >= lap) s -= lap;
  }
  const PathPoint q = path_->at(s);
  RefSample r;
  r.p = rot_ * q.p + offset_;
  r.v = rot_ * (q.t * sd);
  r.a = rot_ * (q.t * sdd + q.kappa * left_normal(q.t) * (sd * sd));
  r.psi = wrap_angle(std::atan2(q.t.y(), q.t.x()) + theta_);
  r.speed = sd;
  r.omega = q.kappa * sd;
  return r;
}

}  // namespace ground::detail
