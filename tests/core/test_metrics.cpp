// Metrics: RMS / max / convergence on synthetic runs, the H2 cost worked by hand.
#include "ground/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "ground/gains.hpp"

namespace ground {
namespace {

// A run with error e(t) along x, sampled every dt.
std::vector<TrackSample> run_with_error(double t_end, double dt, double (*err)(double),
                                        double (*err_rate)(double)) {
  std::vector<TrackSample> run;
  const int n = static_cast<int>(std::lround(t_end / dt));
  for (int i = 0; i <= n; ++i) {
    TrackSample s;
    s.t_s = i * dt;
    s.p_ref = Eigen::Vector2d(0.2 * s.t_s, 1.0);  // any reference; only differences count
    s.v_ref = Eigen::Vector2d(0.2, 0.0);
    s.p = s.p_ref + Eigen::Vector2d(err(s.t_s), 0.0);
    s.v = s.v_ref + Eigen::Vector2d(err_rate(s.t_s), 0.0);
    run.push_back(s);
  }
  return run;
}

TEST(Metrics, DecayingErrorWorkedByHand) {
  // e(t) = 0.1 exp(-t) + 0.001: below 5 mm from t = ln(0.1 / 0.004) = 3.21888 s on.
  const auto run = run_with_error(
      10.0, 1e-3, [](double t) { return 0.1 * std::exp(-t) + 0.001; },
      [](double t) { return -0.1 * std::exp(-t); });
  const TrackingMetrics m = tracking_metrics(run, 5.0, 0.005);
  ASSERT_TRUE(m.convergence_s.has_value());
  EXPECT_NEAR(*m.convergence_s, std::log(0.1 / 0.004), 1e-3);
  // After 5 s: max at t = 5: 0.1 e^-5 + 0.001 = 1.67379e-3 m.
  EXPECT_NEAR(m.max_m, 0.1 * std::exp(-5.0) + 0.001, 1e-12);
  EXPECT_NEAR(m.max_t_s, 5.0, 1e-9);
  // RMS over [5, 10]: mean of (0.001 + 0.1 e^-t)^2 =
  // [1e-6 * 5 + 2e-4 (e^-5 - e^-10) + 0.005 (e^-10 - e^-20)] / 5 (integral, the sample mean
  // matches it to O(dt)).
  const double mean2 = (1e-6 * 5 + 2e-4 * (std::exp(-5.0) - std::exp(-10.0)) +
                        0.005 * (std::exp(-10.0) - std::exp(-20.0))) /
                       5.0;
  EXPECT_NEAR(m.rms_m, std::sqrt(mean2), 1e-7);
  EXPECT_EQ(m.settled_samples, 5001u);
  EXPECT_NEAR(m.final_m, 0.1 * std::exp(-10.0) + 0.001, 1e-12);
}

TEST(Metrics, NeverConverges) {
  const auto run = run_with_error(
      2.0, 0.01, [](double t) { return 0.01 + 0.0 * t; }, [](double) { return 0.0; });
  const TrackingMetrics m = tracking_metrics(run, 0.0, 0.005);
  EXPECT_FALSE(m.convergence_s.has_value());
  EXPECT_NEAR(m.rms_m, 0.01, 1e-12);
  // Always below: converged from the first sample.
  const TrackingMetrics m2 = tracking_metrics(run, 0.0, 0.02);
  ASSERT_TRUE(m2.convergence_s.has_value());
  EXPECT_EQ(*m2.convergence_s, 0.0);
}

TEST(Metrics, ControlledPointKinematics) {
  // theta = 90 deg: C = A + L (0, 1); pdot = (v cos - L w sin, v sin + L w cos) = (-L w, v).
  const Eigen::Vector2d c = controlled_point(1, 2, M_PI / 2, 0.08);
  EXPECT_NEAR(c.x(), 1, 1e-12);
  EXPECT_NEAR(c.y(), 2.08, 1e-12);
  const Eigen::Vector2d v = controlled_point_velocity(M_PI / 2, 0.3, 2.0, 0.08);
  EXPECT_NEAR(v.x(), -0.16, 1e-12);
  EXPECT_NEAR(v.y(), 0.3, 1e-12);
}

TEST(Metrics, H2CostOfAConstantErrorWorkedByHand) {
  // pt = (0.01, 0), pt_dot = 0 for 10 s; g211 = 1, G222 = 4 I, G212 = 0.5 I:
  //   e^T G2 e = pt^T G222^T G222 pt = 16 * 1e-4 = 1.6e-3 (pt_dot = 0 kills the rest)
  //   |g211 pt_dot + G222 pt|^2 = |(0.04, 0)|^2 = 1.6e-3
  //   J = (1.6e-3 + 1.6e-3) * 10 = 0.032 (alpha2 cancels out of u^T U2 u).
  const auto run = run_with_error(
      10.0, 0.02, [](double) { return 0.01; }, [](double) { return 0.0; });
  const H2Weights w{0.3, 1.0, 4 * Eigen::Matrix2d::Identity(), 0.5 * Eigen::Matrix2d::Identity()};
  const H2Cost c = h2_cost(run, w);
  EXPECT_NEAR(c.state_part, 0.016, 1e-12);
  EXPECT_NEAR(c.control_part, 0.016, 1e-12);
  EXPECT_NEAR(c.J, 0.032, 1e-12);
  EXPECT_NEAR(c.horizon_s, 10.0, 1e-9);
  EXPECT_TRUE(c.cross_term_known);
  // Terminal weight G2f = I: adds |e(t_f)|^2 = 1e-4.
  const H2Cost ct = h2_cost(run, w, Eigen::Matrix4d::Identity());
  EXPECT_NEAR(ct.terminal_part, 1e-4, 1e-15);
  EXPECT_NEAR(ct.J, 0.0321, 1e-12);
}

TEST(Metrics, H2CostOfARampMatchesTheExactIntegral) {
  // pt = (a t, 0), pt_dot = (a, 0), a = 0.01, over [0, 2] s; g211 = 2, G222 = 3 I, G212 = I:
  //   e^T G2 e = g211^2 a^2 + 2 a (a t) + 9 (a t)^2,  u^T U2 u = (2 a + 3 a t)^2,
  //   integrand = a^2 [4 + 2t + 9t^2 + 4 + 12 t + 9 t^2] = a^2 (8 + 14 t + 18 t^2),
  //   integral over [0, 2] = a^2 (16 + 28 + 48) = 92 a^2 = 0.0092.
  // Trapezoid error for a quadratic: -(b - a) h^2 f'' / 12 = -2 * 1e-6 * 36 a^2 / 12 = -6e-10.
  const auto run = run_with_error(
      2.0, 1e-3, [](double t) { return 0.01 * t; }, [](double) { return 0.01; });
  const H2Weights w{0.5, 2.0, 3 * Eigen::Matrix2d::Identity(), Eigen::Matrix2d::Identity()};
  EXPECT_NEAR(h2_cost(run, w).J, 0.0092, 1e-9);
}

TEST(Metrics, H2CostFromDerivedGainsOmitsTheCrossTerm) {
  // Derived alpha2 = 0.5, eta = 1, Phi = 1.5 I: g211 = 2, G222 = 3 I, G212 taken as 0, so the
  // ramp's integrand loses 2 pt_dot^T G212 pt = 2 a^2 t: 92 a^2 - 4 a^2 = 88 a^2 = 0.0088.
  const auto run = run_with_error(
      2.0, 1e-3, [](double t) { return 0.01 * t; }, [](double) { return 0.01; });
  GainsConfig g;
  g.h2 = H2Gains{0.5, 1.0, 1.5 * Eigen::Matrix2d::Identity()};
  const H2Cost c = h2_cost(run, g);
  EXPECT_FALSE(c.cross_term_known);
  EXPECT_NEAR(c.J, 0.0088, 1e-9);
}

}  // namespace
}  // namespace ground
