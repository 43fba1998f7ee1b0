// Tracking metrics and the realised H2 cost.
#include "ground/metrics.hpp"

#include <cmath>

#include "ground/gains.hpp"

namespace ground {

Eigen::Vector2d controlled_point(double x, double y, double theta, double L) {
  return {x + L * std::cos(theta), y + L * std::sin(theta)};
}

Eigen::Vector2d controlled_point_velocity(double theta, double v, double omega, double L) {
  const double c = std::cos(theta), s = std::sin(theta);
  return {v * c - L * omega * s, v * s + L * omega * c};
}

TrackingMetrics tracking_metrics(std::span<const TrackSample> run, double settle_s,
                                 double threshold_m) {
  TrackingMetrics m;
  m.samples = run.size();
  m.settle_s = settle_s;
  m.threshold_m = threshold_m;
  if (run.empty()) return m;
  double sum2 = 0;
  for (const auto& s : run) {
    if (s.t_s < settle_s) continue;
    const double e = (s.p - s.p_ref).norm();
    ++m.settled_samples;
    sum2 += e * e;
    if (e > m.max_m) {
      m.max_m = e;
      m.max_t_s = s.t_s;
    }
  }
  if (m.settled_samples > 0) m.rms_m = std::sqrt(sum2 / static_cast<double>(m.settled_samples));
  m.final_m = (run.back().p - run.back().p_ref).norm();
  // The last sample at or above the threshold: convergence is the sample after it.
  std::size_t i = run.size();
  while (i > 0 && (run[i - 1].p - run[i - 1].p_ref).norm() < threshold_m) --i;
  if (i < run.size()) m.convergence_s = run[i].t_s;
  return m;
}

H2Cost h2_cost(std::span<const TrackSample> run, const H2Weights& w,
               const std::optional<Eigen::Matrix4d>& G2f) {
  H2Cost c;
  if (run.empty()) return c;
  const Eigen::Matrix4d G2 = g2_matrix(w);
  auto parts = [&](const TrackSample& s, double& state, double& control) {
    Eigen::Vector4d e;
    e << s.v - s.v_ref, s.p - s.p_ref;
    state = e.dot(G2 * e);
    // u = -(g211 pt_dot + G222 pt) / alpha2, U_2 = alpha2^2 I: u^T U_2 u = |g211 pt_dot + G222
    // pt|^2.
    const Eigen::Vector2d g = w.g211 * e.head<2>() + w.G222 * e.tail<2>();
    control = g.squaredNorm();
  };
  double s0 = 0, c0 = 0;
  parts(run[0], s0, c0);
  for (std::size_t i = 1; i < run.size(); ++i) {
    double s1 = 0, c1 = 0;
    parts(run[i], s1, c1);
    const double dt = run[i].t_s - run[i - 1].t_s;
    c.state_part += 0.5 * dt * (s0 + s1);
    c.control_part += 0.5 * dt * (c0 + c1);
    s0 = s1;
    c0 = c1;
  }
  if (G2f) {
    const TrackSample& last = run.back();
    Eigen::Vector4d e;
    e << last.v - last.v_ref, last.p - last.p_ref;
    c.terminal_part = e.dot(*G2f * e);
  }
  c.horizon_s = run.back().t_s - run.front().t_s;
  c.J = c.state_part + c.control_part + c.terminal_part;
  return c;
}

H2Cost h2_cost(std::span<const TrackSample> run, const GainsConfig& gains,
               const std::optional<Eigen::Matrix4d>& G2f) {
  if (gains.h2_weights) return h2_cost(run, *gains.h2_weights, G2f);
  H2Weights w;
  w.alpha2 = gains.h2.alpha2;
  w.g211 = gains.h2.eta / gains.h2.alpha2;
  w.G222 = gains.h2.Phi / gains.h2.alpha2;
  w.G212 = Eigen::Matrix2d::Zero();
  H2Cost c = h2_cost(run, w, G2f);
  c.cross_term_known = false;
  return c;
}

}  // namespace ground
