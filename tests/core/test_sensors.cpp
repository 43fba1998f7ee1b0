// Sensors: the portable generator, exact encoder quantisation, the INS model and its layout.
#include "ground/sensors.hpp"
#include "plant_params.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <type_traits>

#include "firmware/hal.h"

namespace ground {
namespace {

constexpr double kPi = std::numbers::pi;

// The emulator copies InsReading into fw_ins_reading field by field; same names, same types.
static_assert(std::is_same_v<decltype(InsReading::yaw_rad), decltype(fw_ins_reading::yaw_rad)>);
static_assert(
    std::is_same_v<decltype(InsReading::yaw_rate_radps), decltype(fw_ins_reading::yaw_rate_radps)>);
static_assert(std::is_same_v<decltype(InsReading::ax_mps2), decltype(fw_ins_reading::ax_mps2)>);
static_assert(std::is_same_v<decltype(InsReading::ay_mps2), decltype(fw_ins_reading::ay_mps2)>);
static_assert(std::is_same_v<decltype(InsReading::valid), decltype(fw_ins_reading::valid)>);
static_assert(sizeof(InsReading) == sizeof(fw_ins_reading));
static_assert(offsetof(InsReading, yaw_rate_radps) == offsetof(fw_ins_reading, yaw_rate_radps));
static_assert(offsetof(InsReading, ay_mps2) == offsetof(fw_ins_reading, ay_mps2));
static_assert(offsetof(InsReading, valid) == offsetof(fw_ins_reading, valid));

TEST(Rng, EngineIsTheStandardOne) {
  // [rand.predef]: the 10000th output of a default-constructed mt19937_64 (seed 5489).
  Rng rng(5489u);
  std::uint64_t x = 0;
  for (int i = 0; i < 10000; ++i) x = rng.next_u64();
  EXPECT_EQ(x, 9981545732273789042ull);
}

TEST(Rng, DistributionsAreOurOwnFormulas) {
  // Recompute the first normal pair from the raw engine output with the documented formulas.
  std::mt19937_64 e(42);
  const double u1 = 1.0 - static_cast<double>(e() >> 11) * 0x1.0p-53;
  const double u2 = static_cast<double>(e() >> 11) * 0x1.0p-53;
  const double r = std::sqrt(-2.0 * std::log(u1));
  Rng rng(42);
  EXPECT_EQ(rng.gaussian(), r * std::cos(2 * kPi * u2));
  EXPECT_EQ(rng.gaussian(), r * std::sin(2 * kPi * u2));
  Rng a(7), b(7);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.gaussian(0.5, 2.0), b.gaussian(0.5, 2.0));
}

TEST(Rng, GaussianStatistics) {
  // n = 200000: the sample mean has std 1/sqrt(n) = 0.0022 and the sample variance std
  // sqrt(2/n) = 0.0032, so 0.01 is > 3 sigma; P(|z| < 1) = 0.6827 with std 0.001.
  Rng rng(2024);
  const int n = 200000;
  double sum = 0, sum2 = 0;
  int inside = 0;
  for (int i = 0; i < n; ++i) {
    const double z = rng.gaussian();
    sum += z;
    sum2 += z * z;
    inside += std::fabs(z) < 1.0;
  }
  const double mean = sum / n;
  EXPECT_NEAR(mean, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n - mean * mean, 1.0, 0.01);
  EXPECT_NEAR(static_cast<double>(inside) / n, 0.6827, 0.005);
  double lo = 1, hi = 0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    lo = std::min(lo, u);
    hi = std::max(hi, u);
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
  }
  EXPECT_LT(lo, 1e-4);
  EXPECT_GT(hi, 1 - 1e-4);
}

TEST(Encoder, QuantisesExactly) {
  const QuadratureEncoder enc(1440);
  const double count = 2 * kPi / 1440;  // one count = 4.363 mrad
  EXPECT_NEAR(enc.resolution_rad(), count, 1e-15);
  EXPECT_EQ(enc.counts(0.0), 0);
  EXPECT_EQ(enc.counts(0.999 * count), 0);
  EXPECT_EQ(enc.counts(1.001 * count), 1);
  EXPECT_EQ(enc.counts(2 * kPi), 1440);       // one revolution
  EXPECT_EQ(enc.counts(-0.001 * count), -1);  // floor: just behind zero is -1
  EXPECT_EQ(enc.counts(-2 * kPi + 0.5 * count), -1440);
  EXPECT_EQ(enc.counts(100.5 * count), 100);
  // A half-count phase moves the edges.
  const QuadratureEncoder shifted(1440, 0.5);
  EXPECT_EQ(shifted.counts(0.4 * count), 0);
  EXPECT_EQ(shifted.counts(0.6 * count), 1);
  // 32-bit wrap like a hardware counter: 2^31 counts later the value goes negative.
  const QuadratureEncoder fine(10000000);
  const double big = (2147483648.0 + 0.5) * (2 * kPi / 1e7);
  EXPECT_EQ(fine.counts(big), std::numeric_limits<std::int32_t>::min());
  EXPECT_THROW(QuadratureEncoder(0), ConfigError);
  EXPECT_THROW(QuadratureEncoder(100, 1.0), ConfigError);
}

// The plant tests' robot without friction.
PlantParams params() {
  PlantParams p = test::test_params();
  p.coulomb_friction_nm = 0;
  p.viscous_friction_nms = 0;
  return p;
}

TEST(Encoder, FollowsThePlantWheels) {
  Plant plant(params());
  for (int i = 0; i < 1000; ++i) plant.step(1e-3, 4.0, 6.0);
  const QuadratureEncoder enc(1440);
  const EncoderCounts c = read_encoders(plant, enc, enc);
  EXPECT_EQ(c.left,
            static_cast<std::int32_t>(std::floor(plant.state().wheel_left_rad * 1440 / (2 * kPi))));
  EXPECT_EQ(c.right, static_cast<std::int32_t>(
                         std::floor(plant.state().wheel_right_rad * 1440 / (2 * kPi))));
  EXPECT_GT(c.right, c.left);
}

TEST(Ins, NoiselessReadingIsTheTruth) {
  Plant plant(params());
  for (int i = 0; i < 500; ++i) plant.step(1e-3, 3.0, 6.0);
  InsParams p;
  p.sensor_offset_m = 0.03;
  Ins ins(p, 1);
  const InsReading r = ins.read(plant);
  EXPECT_EQ(r.yaw_rad, static_cast<float>(plant.state().theta_rad));
  EXPECT_EQ(r.yaw_rate_radps, static_cast<float>(plant.state().omega_radps));
  const Eigen::Vector2d a = plant.body_accel_mps2(0.03);
  EXPECT_EQ(r.ax_mps2, static_cast<float>(a.x()));
  EXPECT_EQ(r.ay_mps2, static_cast<float>(a.y()));
  EXPECT_EQ(r.valid, 1);
}

TEST(Ins, NoiseAndBiasHaveTheConfiguredStatistics) {
  Plant plant(params());
  for (int i = 0; i < 300; ++i) plant.step(1e-3, 2.0, 5.0);
  InsParams p = InsParams::table().read(jsonconf::parse(R"({
      "yaw_noise_std_rad": 0.01, "yaw_rate_noise_std_radps": 0.02,
      "yaw_rate_bias_radps": 0.005, "accel_noise_std_mps2": 0.1})",
                                                        "ins"),
                                        jsonconf::Source{"ins"});
  Ins ins(p, 99);
  const int n = 20000;
  double e_yaw = 0, e_yaw2 = 0, e_rate = 0, e_ax2 = 0;
  const double yaw = plant.state().theta_rad, rate = plant.state().omega_radps;
  const double ax = plant.body_accel_mps2().x();
  for (int i = 0; i < n; ++i) {
    const InsReading r = ins.read(plant);  // the same state: only the noise changes
    e_yaw += r.yaw_rad - yaw;
    e_yaw2 += (r.yaw_rad - yaw) * (r.yaw_rad - yaw);
    e_rate += r.yaw_rate_radps - rate;
    e_ax2 += (r.ax_mps2 - ax) * (r.ax_mps2 - ax);
  }
  // Standard errors: mean yaw 0.01 / sqrt(n) = 7e-5; mean rate 0.02 / sqrt(n) = 1.4e-4;
  // std estimates to ~0.5% of their value.
  EXPECT_NEAR(e_yaw / n, 0.0, 4e-4);
  EXPECT_NEAR(std::sqrt(e_yaw2 / n), 0.01, 3e-4);
  EXPECT_NEAR(e_rate / n, 0.005, 7e-4);
  EXPECT_NEAR(std::sqrt(e_ax2 / n), 0.1, 3e-3);
  // Reproducible: the same seed gives the same readings.
  Ins a(p, 5), b(p, 5);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(a.read(plant).yaw_rad, b.read(plant).yaw_rad);
}

TEST(Ins, OffsetAndDrift) {
  Plant plant(params());
  for (int i = 0; i < 2000; ++i) plant.step(1e-3, 0.0, 0.0);  // at rest for 2 s
  InsParams p;
  p.yaw_offset_rad = 0.1;
  p.yaw_drift_radps = 0.01;
  Ins ins(p, 1);
  // yaw = 0 + 0.1 + 0.01 * 2 s
  EXPECT_NEAR(ins.read(plant).yaw_rad, 0.12, 1e-6);
  EXPECT_THROW(
      InsParams::table().read(jsonconf::parse(R"({"yaw_noise": 1})", "i"), jsonconf::Source{"i"}),
      ConfigError);
}

}  // namespace
}  // namespace ground
