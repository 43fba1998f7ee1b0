// H2 gain design and validation (DESIGN.md section 3, paper eqs. 3.10-3.21).
//
// From the weights: eta = alpha2 g211, Phi = alpha2 G222, X2 = g211 G222 - G212, and the
// conditions under which the closed form solves the Riccati-like equation (3.4):
//   G222 symmetric positive definite,
//   G2 = [[g211^2 I, G212], [G212^T, G222^T G222]] positive definite,
//   X2 symmetric positive definite (3.13-3.14),
// each checked with a Cholesky factorisation (Eigen LLT) after an explicit symmetry test (LLT
// reads one triangle only). Derived gains alone (eta, Phi) can only be checked for Phi
// symmetric positive definite and for the robot's safe bounds.
//
// Error dynamics once s = eta pt_dot + Phi pt has converged: pt_dot = -(Phi/eta) pt, so each
// eigenvalue lambda_i of Phi gives a time constant tau_i = eta / lambda_i. Under a constant
// disturbance force F_d the error settles at pt = alpha2^2 eta Phi^-1 F_d: the position
// stiffness is K = Phi / (alpha2^2 eta) [N/m] (eigenvalues reported), the velocity damping of
// the s-loop 1/alpha2^2 [N s/m]. With the robot's model, the s-loop H_p s_dot = -s / alpha2^2
// has time constants alpha2^2 * eig(H_p) = alpha2^2 {m_eff, I_eff / L^2}.
#pragma once

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

#include "ground/config.hpp"

namespace ground {

// eta = alpha2 g211, Phi = alpha2 G222.
H2Gains derive_h2(const H2Weights& w);
// X2 = g211 G222 - G212 (3.13-3.14).
Eigen::Matrix2d x2_matrix(const H2Weights& w);
// G2 = [[g211^2 I, G212], [G212^T, G222^T G222]] (3.20).
Eigen::Matrix4d g2_matrix(const H2Weights& w);

struct GainCheck {
  enum class Status { kPass, kFail, kSkip };
  std::string name;  // "G222 symmetric positive definite"
  Status status = Status::kSkip;
  std::string detail;  // eigenvalues, the failing element, or why it was skipped
};

struct GainReport {
  GainsConfig gains;                  // as given (h2 derived when weights were given)
  std::optional<Eigen::Matrix2d> X2;  // when weights were given
  std::vector<GainCheck> checks;
  Eigen::Vector2d phi_eigenvalues{0, 0};   // [1/s] ascending
  Eigen::Vector2d time_constants_s{0, 0};  // [s] eta / lambda_i, for the ascending lambdas
  Eigen::Vector2d stiffness_npm{0, 0};     // [N/m] eigenvalues of Phi / (alpha2^2 eta)
  double damping_nspm = 0;                 // [N s/m] 1 / alpha2^2
  std::optional<Eigen::Vector2d> s_time_constants_s;  // [s] alpha2^2 {m_eff, I_eff/L^2}

  bool ok() const;  // no check failed
};

// Runs every check (robot: optional, adds the s-loop time constants). Never throws for bad
// gains: failures are in the report.
GainReport design_gains(const GainsConfig& gains, const RobotConfig* robot = nullptr);

// @throws ConfigError "<source>: gain check failed: <name> (<detail>)" for the first failure.
void require_valid(const GainReport& report, const std::string& source);

// True when A is symmetric to a relative tolerance (1e-9 of its largest element).
bool is_symmetric(const Eigen::MatrixXd& a);
// Symmetric and LLT succeeds.
bool is_spd(const Eigen::MatrixXd& a);

}  // namespace ground
