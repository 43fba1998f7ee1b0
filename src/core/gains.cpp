// H2 gain design: derived gains, the definiteness checks, time constants, stiffness.
#include "ground/gains.hpp"

#include <fmt/format.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <cmath>
#include <limits>

namespace ground {

H2Gains derive_h2(const H2Weights& w) {
  H2Gains g;
  g.alpha2 = w.alpha2;
  g.eta = w.alpha2 * w.g211;
  g.Phi = w.alpha2 * w.G222;
  return g;
}

Eigen::Matrix2d x2_matrix(const H2Weights& w) {
  return w.g211 * w.G222 - w.G212;
}

Eigen::Matrix4d g2_matrix(const H2Weights& w) {
  Eigen::Matrix4d g = Eigen::Matrix4d::Zero();
  g.topLeftCorner<2, 2>() = w.g211 * w.g211 * Eigen::Matrix2d::Identity();
  g.topRightCorner<2, 2>() = w.G212;
  g.bottomLeftCorner<2, 2>() = w.G212.transpose();
  g.bottomRightCorner<2, 2>() = w.G222.transpose() * w.G222;
  return g;
}

bool is_symmetric(const Eigen::MatrixXd& a) {
  if (a.rows() != a.cols()) return false;
  const double scale = std::max(1.0, a.cwiseAbs().maxCoeff());
  return ((a - a.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * scale);
}

bool is_spd(const Eigen::MatrixXd& a) {
  if (!is_symmetric(a) || !a.allFinite()) return false;
  const Eigen::LLT<Eigen::MatrixXd> llt(a);
  return llt.info() == Eigen::Success;
}

namespace {

std::string matrix_text(const Eigen::MatrixXd& m) {
  std::string s = "[";
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    s += r ? ", [" : "[";
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      s += fmt::format("{}{:.6g}", c ? ", " : "", m(r, c));
    s += "]";
  }
  return s + "]";
}

std::string eigen_text(const Eigen::VectorXd& v) {
  std::string s;
  for (Eigen::Index i = 0; i < v.size(); ++i) s += fmt::format("{}{:.6g}", i ? ", " : "", v(i));
  return s;
}

// Symmetric positive definite check of a named matrix, with the detail a user needs.
GainCheck spd_check(std::string name, const Eigen::MatrixXd& a, bool symmetric_by_construction) {
  GainCheck c;
  c.name = std::move(name);
  if (!a.allFinite()) {
    c.status = GainCheck::Status::kFail;
    c.detail = "not finite: " + matrix_text(a);
    return c;
  }
  if (!symmetric_by_construction && !is_symmetric(a)) {
    c.status = GainCheck::Status::kFail;
    for (Eigen::Index r = 0; r < a.rows(); ++r) {
      for (Eigen::Index k = r + 1; k < a.cols(); ++k) {
        if (a(r, k) != a(k, r) && c.detail.empty()) {
          c.detail = fmt::format("not symmetric: element ({},{}) = {:.6g} but ({},{}) = {:.6g}",
                                 r + 1, k + 1, a(r, k), k + 1, r + 1, a(k, r));
        }
      }
    }
    return c;
  }
  const Eigen::MatrixXd sym = 0.5 * (a + a.transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(sym, Eigen::EigenvaluesOnly);
  const Eigen::LLT<Eigen::MatrixXd> llt(sym);
  const bool pd = llt.info() == Eigen::Success && es.eigenvalues().minCoeff() > 0;
  c.status = pd ? GainCheck::Status::kPass : GainCheck::Status::kFail;
  c.detail = "eigenvalues " + eigen_text(es.eigenvalues());
  if (!pd) c.detail += " (not all > 0)";
  return c;
}

GainCheck skipped(std::string name, std::string why) {
  return GainCheck{std::move(name), GainCheck::Status::kSkip, std::move(why)};
}

}  // namespace

bool GainReport::ok() const {
  for (const auto& c : checks) {
    if (c.status == GainCheck::Status::kFail) return false;
  }
  return true;
}

GainReport design_gains(const GainsConfig& gains, const RobotConfig* robot) {
  GainReport r;
  r.gains = gains;
  const H2Gains& h = gains.h2;
  const char* kNoWeights = "derived gains given: the weights are unknown";
  if (gains.h2_weights) {
    const H2Weights& w = *gains.h2_weights;
    r.X2 = x2_matrix(w);
    r.checks.push_back(spd_check("G222 symmetric positive definite", w.G222, false));
    r.checks.push_back(spd_check("G2 = [[g211^2 I, G212], [G212^T, G222^T G222]] positive definite",
                                 g2_matrix(w), false));
    r.checks.push_back(
        spd_check("X2 = g211 G222 - G212 symmetric positive definite", *r.X2, false));
  } else {
    r.checks.push_back(skipped("G222 symmetric positive definite", kNoWeights));
    r.checks.push_back(skipped("G2 positive definite", kNoWeights));
    r.checks.push_back(skipped("X2 symmetric positive definite", kNoWeights));
  }
  r.checks.push_back(spd_check("Phi = alpha2 G222 symmetric positive definite", h.Phi, false));
  GainCheck wire{"SET_GAINS within the robot's safe bounds", GainCheck::Status::kPass, ""};
  try {
    const rl_set_gains g = to_wire(gains);
    wire.detail = fmt::format("controller {}, eta {:.6g}, Phi11 {:.6g}, Phi12 {:.6g}, Phi22 {:.6g}",
                              controller_name(gains.controller), g.h2_eta, g.h2_phi11, g.h2_phi12,
                              g.h2_phi22);
  } catch (const ConfigError& e) {
    wire.status = GainCheck::Status::kFail;
    wire.detail = e.what();
  }
  r.checks.push_back(wire);

  const Eigen::Matrix2d sym = 0.5 * (h.Phi + h.Phi.transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(sym, Eigen::EigenvaluesOnly);
  r.phi_eigenvalues = es.eigenvalues();
  const double a2 = h.alpha2 * h.alpha2;
  for (int i = 0; i < 2; ++i) {
    const double lambda = r.phi_eigenvalues(i);
    r.time_constants_s(i) = lambda > 0 ? h.eta / lambda : std::numeric_limits<double>::infinity();
    r.stiffness_npm(i) = lambda / (a2 * h.eta);
  }
  r.damping_nspm = 1.0 / a2;
  if (robot) {
    const double L = robot->lookahead_m;
    r.s_time_constants_s = Eigen::Vector2d(a2 * robot->effective_mass_kg(),
                                           a2 * robot->effective_inertia_kgm2() / (L * L));
  }
  return r;
}

void require_valid(const GainReport& report, const std::string& source) {
  for (const auto& c : report.checks) {
    if (c.status == GainCheck::Status::kFail) {
      throw ConfigError(fmt::format("{}: gain check failed: {} ({})", source, c.name, c.detail));
    }
  }
}

}  // namespace ground
