#include "ground/derived_trajectory.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/core.h>

#include "ground/error.hpp"

namespace ground {
namespace {

RefSample to_ref(const wire::Setpoint& s) {
  RefSample r;
  r.p = {s.x, s.y};
  r.v = {s.vx, s.vy};
  r.a = {s.ax, s.ay};
  r.speed = r.v.norm();
  r.psi = std::atan2(s.vy, s.vx);
  if (r.speed > 1e-9) r.omega = (s.vx * s.ay - s.vy * s.ax) / (r.speed * r.speed);
  return r;
}

class ResumedTrajectory final : public Trajectory {
 public:
  ResumedTrajectory(std::shared_ptr<const Trajectory> base, double t0, double ramp,
                    const Pose2& pose)
      : base_(std::move(base)), t0_(t0), ramp_(std::max(0.0, ramp)) {
    offset_ = Eigen::Vector2d(pose.x, pose.y) - base_->sample(t0_).p;
    duration_ = std::max(0.0, base_->duration() - t0_) + 0.5 * ramp_;
    // The distance left, by Simpson's rule on the base's speed (the warp only re-times it).
    const double span = std::max(0.0, base_->duration() - t0_);
    const int n = std::max(2, 2 * static_cast<int>(std::ceil(span / 0.002)));
    const double h = span / n;
    double sum = 0;
    for (int i = 0; i <= n; ++i) {
      const double c = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
      sum += c * base_->sample(t0_ + i * h).speed;
    }
    length_ = sum * h / 3.0;
  }

  double duration() const override { return duration_; }
  double length() const override { return length_; }
  std::string describe() const override {
    return fmt::format("resumed at t = {:.3f} s (ramp {:.3g} s) of {}", t0_, ramp_,
                       base_->describe());
  }

  RefSample sample(double tau) const override {
    double w = 0, wd = 0, wdd = 0;
    if (tau <= 0) {
      w = wd = wdd = 0;
    } else if (ramp_ > 0 && tau < ramp_) {
      const double x = tau / ramp_;
      w = ramp_ * (x * x * x - 0.5 * x * x * x * x);
      wd = x * x * (3.0 - 2.0 * x);
      wdd = 6.0 * x * (1.0 - x) / ramp_;
    } else {
      w = 0.5 * ramp_ + (tau - ramp_);
      wd = 1;
      wdd = 0;
    }
    const RefSample b = base_->sample(t0_ + w);
    RefSample r = b;
    r.p = b.p + offset_;
    r.v = b.v * wd;
    r.a = b.a * (wd * wd) + b.v * wdd;
    r.speed = b.speed * wd;
    r.omega = b.omega * wd;
    return r;
  }

 private:
  std::shared_ptr<const Trajectory> base_;
  double t0_;
  double ramp_;
  Eigen::Vector2d offset_;
  double duration_ = 0;
  double length_ = 0;
};

class RotatedTrajectory final : public Trajectory {
 public:
  RotatedTrajectory(std::shared_ptr<const Trajectory> base, double angle)
      : base_(std::move(base)), angle_(angle), c_(std::cos(angle)), s_(std::sin(angle)) {}
  double duration() const override { return base_->duration(); }
  double length() const override { return base_->length(); }
  std::string describe() const override {
    return fmt::format("{} (turned by {:.4f} rad)", base_->describe(), angle_);
  }
  RefSample sample(double t) const override {
    RefSample r = base_->sample(t);
    const auto turn = [this](const Eigen::Vector2d& v) {
      return Eigen::Vector2d(c_ * v.x() - s_ * v.y(), s_ * v.x() + c_ * v.y());
    };
    r.p = turn(r.p);
    r.v = turn(r.v);
    r.a = turn(r.a);
    r.psi = std::remainder(r.psi + angle_, 2.0 * M_PI);
    return r;
  }

 private:
  std::shared_ptr<const Trajectory> base_;
  double angle_, c_, s_;  // [rad], cos, sin
};

class TimeScaled final : public Trajectory {
 public:
  TimeScaled(std::shared_ptr<const Trajectory> base, double speed)
      : base_(std::move(base)), k_(speed) {}
  double duration() const override { return base_->duration() / k_; }
  RefSample sample(double t) const override {
    RefSample r = base_->sample(t * k_);
    r.v *= k_;
    r.a *= k_ * k_;
    r.speed *= k_;
    r.omega *= k_;
    return r;
  }
  double length() const override { return base_->length(); }
  std::string describe() const override { return fmt::format("{} at {}x", base_->describe(), k_); }

 private:
  std::shared_ptr<const Trajectory> base_;
  double k_;
};

class Sampled final : public Trajectory {
 public:
  Sampled(std::vector<wire::Setpoint> s, double h) : s_(std::move(s)), h_(h) {
    for (std::size_t i = 1; i < s_.size(); ++i)
      length_ += std::hypot(s_[i].x - s_[i - 1].x, s_[i].y - s_[i - 1].y);
  }
  double duration() const override { return static_cast<double>(s_.size() - 1) * h_; }
  RefSample sample(double t) const override {
    if (t <= 0) return to_ref(s_.front());
    const double pos = t / h_;
    const auto k = static_cast<std::size_t>(std::floor(pos));
    if (k + 1 >= s_.size()) {
      RefSample r = to_ref(s_.back());
      r.v.setZero();
      r.a.setZero();
      r.speed = r.omega = 0;
      return r;
    }
    return to_ref(interpolate(s_[k], s_[k + 1], h_, pos - static_cast<double>(k)));
  }
  double length() const override { return length_; }
  std::string describe() const override {
    return fmt::format("recorded setpoints: {} samples every {} ms", s_.size(), h_ * 1000.0);
  }

 private:
  std::vector<wire::Setpoint> s_;
  double h_;
  double length_ = 0;
};

}  // namespace

wire::Setpoint interpolate(const wire::Setpoint& a, const wire::Setpoint& b, double h, double u) {
  // Hermite basis (u in [0, 1]): p = p0 + dp h01 + h (h10 m0 + h11 m1), as the firmware.
  const double u2 = u * u, u3 = u2 * u;
  const double h01 = 3 * u2 - 2 * u3, h10 = u3 - 2 * u2 + u, h11 = u3 - u2;
  const double d01 = 6 * u - 6 * u2, d10 = 3 * u2 - 4 * u + 1, d11 = 3 * u2 - 2 * u;
  wire::Setpoint r;
  r.x = a.x + (b.x - a.x) * h01 + h * (h10 * a.vx + h11 * b.vx);
  r.y = a.y + (b.y - a.y) * h01 + h * (h10 * a.vy + h11 * b.vy);
  r.vx = (b.x - a.x) * d01 / h + d10 * a.vx + d11 * b.vx;
  r.vy = (b.y - a.y) * d01 / h + d10 * a.vy + d11 * b.vy;
  r.ax = (1 - u) * a.ax + u * b.ax;
  r.ay = (1 - u) * a.ay + u * b.ay;
  return r;
}

std::shared_ptr<const Trajectory> make_resumed(std::shared_ptr<const Trajectory> base,
                                               double t_resume, double ramp_s, const Pose2& pose) {
  return std::make_shared<ResumedTrajectory>(std::move(base), t_resume, ramp_s, pose);
}

std::shared_ptr<const Trajectory> make_rotated(std::shared_ptr<const Trajectory> base,
                                               double angle) {
  return std::make_shared<RotatedTrajectory>(std::move(base), angle);
}

std::shared_ptr<const Trajectory> make_time_scaled(std::shared_ptr<const Trajectory> base,
                                                   double speed) {
  if (!(speed > 0 && speed <= 100)) {
    throw ConfigError(fmt::format("speed factor {} is outside (0, 100]", speed));
  }
  return std::make_shared<TimeScaled>(std::move(base), speed);
}

std::shared_ptr<const Trajectory> make_sampled(std::vector<wire::Setpoint> samples,
                                               double period_s) {
  if (samples.size() < 2)
    throw ConfigError(
        fmt::format("a sampled reference needs >= 2 samples, got {}", samples.size()));
  if (!(period_s > 0)) throw ConfigError(fmt::format("sample period {} s must be > 0", period_s));
  return std::make_shared<Sampled>(std::move(samples), period_s);
}

}  // namespace ground
