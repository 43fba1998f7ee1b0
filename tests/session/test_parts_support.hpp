// Helpers for the unit tests of the session's parts (include/ground/session/): simple
// trajectories whose samples are known in closed form.
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include "ground/trajectory.hpp"

namespace ground::test {

// p(t) = (speed t, 0) for t in [0, duration], at rest at either end; heading psi = turn_rate t
// (a made-up heading, so that resume planning's turning can be checked), velocity along it.
class StraightTestTrajectory : public Trajectory {
 public:
  StraightTestTrajectory(double duration_s, double speed_mps, double turn_rate_radps = 0.0)
      : duration_(duration_s), speed_(speed_mps), turn_rate_(turn_rate_radps) {}
  double duration() const override { return duration_; }
  RefSample sample(double t) const override {
    const double tc = std::clamp(t, 0.0, duration_);
    RefSample r;
    r.p = {speed_ * tc, 0.0};
    r.psi = turn_rate_ * tc;
    const bool moving = t > 0.0 && t < duration_;
    r.speed = moving ? speed_ : 0.0;
    r.v = {r.speed * std::cos(r.psi), r.speed * std::sin(r.psi)};
    return r;
  }
  double length() const override { return speed_ * duration_; }
  std::string describe() const override { return "straight test trajectory"; }

 private:
  double duration_, speed_, turn_rate_;
};

inline std::shared_ptr<const Trajectory> straight(double duration_s, double speed_mps,
                                                  double turn_rate_radps = 0.0) {
  return std::make_shared<StraightTestTrajectory>(duration_s, speed_mps, turn_rate_radps);
}

}  // namespace ground::test
