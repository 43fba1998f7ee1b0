// Tracking metrics of a run: error of the controlled point against the reference, RMS and
// max after a settling time, convergence time, and the realised H2 cost J of paper eq. 3.1.
//
// The same functions serve the estimated error (robot telemetry) and the true one (the
// emulator's truth log): the caller decides what goes into TrackSample.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <optional>
#include <span>
#include <string>

#include "ground/config.hpp"

namespace ground {

// One time step of a run: the controlled point (its position and velocity) and the reference.
struct TrackSample {
  double t_s = 0;               // [s] trajectory time
  Eigen::Vector2d p{0, 0};      // [m] controlled point C
  Eigen::Vector2d v{0, 0};      // [m/s] its velocity
  Eigen::Vector2d p_ref{0, 0};  // [m] p_r
  Eigen::Vector2d v_ref{0, 0};  // [m/s] pdot_r
};

// C = A + L (cos theta, sin theta) and its velocity J(theta) (v, omega) =
// (v cos theta - L omega sin theta, v sin theta + L omega cos theta).
Eigen::Vector2d controlled_point(double x_m, double y_m, double theta_rad, double lookahead_m);
Eigen::Vector2d controlled_point_velocity(double theta_rad, double v_mps, double omega_radps,
                                          double lookahead_m);

struct TrackingMetrics {
  std::size_t samples = 0;          // all samples
  std::size_t settled_samples = 0;  // samples with t >= settle_s
  double settle_s = 0;              // [s]
  double rms_m = 0;                 // [m] sqrt(mean |p - p_r|^2) over the settled samples
  double max_m = 0;                 // [m] max |p - p_r| over the settled samples
  double max_t_s = 0;               // [s] where
  double final_m = 0;               // [m] error at the last sample
  double threshold_m = 0;           // [m]
  // [s] first sample time after which the error stays below threshold_m to the end;
  // std::nullopt when the last sample is not below it.
  std::optional<double> convergence_s;
};

// Samples in time order. RMS is over samples (telemetry is periodic), not time-weighted.
TrackingMetrics tracking_metrics(std::span<const TrackSample> run, double settle_s,
                                 double threshold_m);

// The H2 cost of eq. 3.1 over a finite horizon [t_0, t_f] (the samples' span):
//   J = e(t_f)^T G_2f e(t_f) + integral (e^T G_2 e + u^T U_2 u) dt,
//   e = [pt_dot; pt], pt = p - p_r, G_2 = [[g211^2 I, G212], [G212^T, G222^T G222]],
//   U_2 = alpha2^2 I, u = -(1/alpha2)(g211 pt_dot + G222 pt),
// so u^T U_2 u = |g211 pt_dot + G222 pt|^2. Trapezoidal rule over the samples.
// The terminal term is left out unless G2f is given.
// With only the derived gains (alpha2, eta, Phi) known, g211 = eta / alpha2 and
// G222 = Phi / alpha2 are recovered but G212 is not: it is taken as 0 (a valid weight choice
// for any Phi > 0, with X2 = g211 G222), i.e. the cross term 2 pt_dot^T G212 pt is omitted,
// and cross_term_known is false.
struct H2Cost {
  double J = 0;                  // total
  double state_part = 0;         // integral of e^T G_2 e
  double control_part = 0;       // integral of u^T U_2 u
  double terminal_part = 0;      // e(t_f)^T G_2f e(t_f) (0 without G2f)
  double horizon_s = 0;          // t_f - t_0
  bool cross_term_known = true;  // false when G212 was taken as 0 (derived gains only)
};
H2Cost h2_cost(std::span<const TrackSample> run, const GainsConfig& gains,
               const std::optional<Eigen::Matrix4d>& G2f = std::nullopt);
H2Cost h2_cost(std::span<const TrackSample> run, const H2Weights& weights,
               const std::optional<Eigen::Matrix4d>& G2f = std::nullopt);

}  // namespace ground
