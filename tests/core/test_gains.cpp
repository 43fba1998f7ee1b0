// Gain design: derived gains, the three weight checks, Phi, the wire bounds, time constants.
#include "ground/gains.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace ground {
namespace {

using ::testing::HasSubstr;
using Status = GainCheck::Status;

GainsConfig with_weights(double alpha2, double g211, const Eigen::Matrix2d& G222,
                         const Eigen::Matrix2d& G212) {
  GainsConfig g;
  g.controller = Controller::kH2;
  g.h2_weights = H2Weights{alpha2, g211, G222, G212};
  g.h2 = derive_h2(*g.h2_weights);
  g.kanayama = {4, 100, 20};
  g.pi = {0.5, 7};
  return g;
}

const GainCheck& check(const GainReport& r, const std::string& prefix) {
  for (const auto& c : r.checks) {
    if (c.name.rfind(prefix, 0) == 0) return c;
  }
  throw std::runtime_error("no check " + prefix);
}

TEST(Gains, DerivedGainsFromWeights) {
  Eigen::Matrix2d G222, G212;
  G222 << 4, 1, 1, 3;
  G212 << 0.5, 0.2, 0.2, 0.1;
  const H2Weights w{0.5, 2.0, G222, G212};
  const H2Gains h = derive_h2(w);
  EXPECT_DOUBLE_EQ(h.eta, 1.0);        // 0.5 * 2
  EXPECT_DOUBLE_EQ(h.Phi(0, 1), 0.5);  // 0.5 * 1
  EXPECT_DOUBLE_EQ(h.Phi(1, 1), 1.5);  // 0.5 * 3
  // X2 = g211 G222 - G212 = [[8 - 0.5, 2 - 0.2], [2 - 0.2, 6 - 0.1]]
  const Eigen::Matrix2d x2 = x2_matrix(w);
  EXPECT_DOUBLE_EQ(x2(0, 0), 7.5);
  EXPECT_DOUBLE_EQ(x2(0, 1), 1.8);
  EXPECT_DOUBLE_EQ(x2(1, 1), 5.9);
  // G2 = [[4 I, G212], [G212^T, G222^T G222]]; G222^2 = [[17, 7], [7, 10]]
  const Eigen::Matrix4d g2 = g2_matrix(w);
  EXPECT_DOUBLE_EQ(g2(0, 0), 4);
  EXPECT_DOUBLE_EQ(g2(0, 2), 0.5);
  EXPECT_DOUBLE_EQ(g2(3, 0), 0.2);
  EXPECT_DOUBLE_EQ(g2(2, 2), 17);
  EXPECT_DOUBLE_EQ(g2(2, 3), 7);
  EXPECT_DOUBLE_EQ(g2(3, 3), 10);
}

TEST(Gains, DefaultsPassWithTimeConstantsAndStiffness) {
  const GainsConfig g = GainsConfig::load(std::string(GROUND_SOURCE_DIR) + "/config/gains.json");
  const RobotConfig robot =
      RobotConfig::load(std::string(GROUND_SOURCE_DIR) + "/config/robot.json");
  const GainReport r = design_gains(g, &robot);
  EXPECT_TRUE(r.ok());
  for (const auto& c : r.checks) EXPECT_EQ(c.status, Status::kPass) << c.name << ": " << c.detail;
  // tau = eta / lambda(Phi) = 0.08 / 1.92 = 0.0416667 s (both)
  EXPECT_NEAR(r.time_constants_s(0), 0.08 / 1.92, 1e-12);
  EXPECT_NEAR(r.time_constants_s(1), 0.08 / 1.92, 1e-12);
  // stiffness = lambda / (alpha2^2 eta) = 1.92 / (0.0064 * 0.08) = 3750 N/m
  EXPECT_NEAR(r.stiffness_npm(0), 3750.0, 1e-6);
  // damping 1 / alpha2^2 = 156.25 N s/m
  EXPECT_NEAR(r.damping_nspm, 156.25, 1e-9);
  // s-loop: alpha2^2 m_eff = 0.0064 * 2.234694 = 0.0143020 s;
  //         alpha2^2 I_eff / L^2 = 0.0064 * 0.0174969 / 0.0064 = 0.0174969 s
  ASSERT_TRUE(r.s_time_constants_s.has_value());
  EXPECT_NEAR((*r.s_time_constants_s)(0), 0.0143020, 1e-6);
  EXPECT_NEAR((*r.s_time_constants_s)(1), 0.0174969, 1e-6);
}

TEST(Gains, TimeConstantsFollowTheEigenvaluesOfPhi) {
  Eigen::Matrix2d G222;
  G222 << 3, 1, 1, 3;  // eigenvalues 2 and 4
  const GainReport r = design_gains(with_weights(0.5, 1.0, G222, Eigen::Matrix2d::Zero()));
  EXPECT_TRUE(r.ok());
  // Phi = 0.5 G222: eigenvalues 1 and 2; eta = 0.5: tau = 0.5 / 1 = 0.5 s and 0.5 / 2 = 0.25 s
  EXPECT_NEAR(r.phi_eigenvalues(0), 1.0, 1e-12);
  EXPECT_NEAR(r.time_constants_s(0), 0.5, 1e-12);
  EXPECT_NEAR(r.time_constants_s(1), 0.25, 1e-12);
  // stiffness = lambda / (alpha2^2 eta) = 1 / (0.25 * 0.5) = 8 and 16 N/m
  EXPECT_NEAR(r.stiffness_npm(0), 8, 1e-12);
  EXPECT_NEAR(r.stiffness_npm(1), 16, 1e-12);
}

TEST(Gains, AsymmetricG222Fails) {
  Eigen::Matrix2d G222;
  G222 << 4, 1, 0, 4;
  const GainReport r = design_gains(with_weights(0.12, 1, G222, Eigen::Matrix2d::Zero()));
  EXPECT_FALSE(r.ok());
  const GainCheck& c = check(r, "G222");
  EXPECT_EQ(c.status, Status::kFail);
  EXPECT_EQ(c.detail, "not symmetric: element (1,2) = 1 but (2,1) = 0");
}

TEST(Gains, IndefiniteG222Fails) {
  Eigen::Matrix2d G222;
  G222 << 1, 2, 2, 1;  // eigenvalues -1, 3
  const GainReport r = design_gains(with_weights(0.12, 1, G222, Eigen::Matrix2d::Zero()));
  EXPECT_EQ(check(r, "G222").status, Status::kFail);
  EXPECT_EQ(check(r, "G222").detail, "eigenvalues -1, 3 (not all > 0)");
  EXPECT_EQ(check(r, "Phi").status, Status::kFail);
  EXPECT_EQ(check(r, "SET_GAINS").status, Status::kFail);
  EXPECT_THAT(check(r, "SET_GAINS").detail, HasSubstr("Phi not positive definite"));
  // G2 = [[I, 0], [0, G222^2]] is positive definite (G222^2 has eigenvalues 1 and 9) even though
  // G222 is not: the separate G222 check is what catches it.
  EXPECT_EQ(check(r, "G2 =").status, Status::kPass);
}

TEST(Gains, LargeCrossWeightBreaksG2AndX2) {
  // g211 = 1, G222 = I, G212 = 2 I: G2 = [[I, 2I], [2I, I]] has eigenvalues -1 and 3;
  // X2 = I - 2 I = -I.
  const GainReport r = design_gains(
      with_weights(0.12, 1, Eigen::Matrix2d::Identity(), 2 * Eigen::Matrix2d::Identity()));
  EXPECT_EQ(check(r, "G222").status, Status::kPass);
  EXPECT_EQ(check(r, "G2 =").status, Status::kFail);
  EXPECT_EQ(check(r, "G2 =").detail, "eigenvalues -1, -1, 3, 3 (not all > 0)");
  EXPECT_EQ(check(r, "X2").status, Status::kFail);
  EXPECT_EQ(check(r, "X2").detail, "eigenvalues -1, -1 (not all > 0)");
  EXPECT_THROW(require_valid(r, "gains.json"), ConfigError);
}

TEST(Gains, AsymmetricCrossWeightBreaksOnlyX2) {
  // G212 = [[0, 0.5], [-0.5, 0]]: G212^T G212 = 0.25 I, so the Schur complement
  // G222^2 - G212^T G212 / g211^2 = 0.75 I > 0 and G2 is positive definite, but
  // X2 = I - G212 = [[1, -0.5], [0.5, 1]] is not symmetric (3.13 and 3.14 disagree).
  Eigen::Matrix2d G212;
  G212 << 0, 0.5, -0.5, 0;
  const GainReport r = design_gains(with_weights(0.12, 1, Eigen::Matrix2d::Identity(), G212));
  EXPECT_EQ(check(r, "G2 =").status, Status::kPass);
  EXPECT_EQ(check(r, "X2").status, Status::kFail);
  EXPECT_EQ(check(r, "X2").detail, "not symmetric: element (1,2) = -0.5 but (2,1) = 0.5");
  try {
    require_valid(r, "gains.json");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "gains.json: gain check failed: X2 = g211 G222 - G212 symmetric positive "
                 "definite (not symmetric: element (1,2) = -0.5 but (2,1) = 0.5)");
  }
}

TEST(Gains, DerivedGainsSkipWeightChecks) {
  GainsConfig g = with_weights(0.12, 1, 4 * Eigen::Matrix2d::Identity(), Eigen::Matrix2d::Zero());
  g.h2_weights.reset();
  const GainReport r = design_gains(g);
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(check(r, "G222").status, Status::kSkip);
  EXPECT_EQ(check(r, "X2").status, Status::kSkip);
  EXPECT_EQ(check(r, "Phi").status, Status::kPass);
  EXPECT_FALSE(r.X2.has_value());
}

TEST(Gains, DerivedGainsOutsideTheWireBoundsFail) {
  // eta = alpha2 g211 = 0.001 * 0.01 = 1e-5 < 1e-4, the robot's lower bound.
  const GainReport r =
      design_gains(with_weights(0.001, 0.01, Eigen::Matrix2d::Identity(), Eigen::Matrix2d::Zero()));
  EXPECT_EQ(check(r, "SET_GAINS").status, Status::kFail);
  EXPECT_THAT(check(r, "SET_GAINS").detail,
              HasSubstr("h2_eta = 1e-05 refused by the robot's safe bounds"));
}

}  // namespace
}  // namespace ground
