// Setpoint ring buffer (credit, gap, overlap, END, release) and Hermite interpolation.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "firmware/fw_setpoints.h"

namespace {

rl_setpoints frame(uint32_t first, uint8_t count, uint16_t period = 10, uint8_t flags = 0) {
  rl_setpoints m{};
  m.first_index = first;
  m.period_ms = period;
  m.count = count;
  m.flags = flags;
  for (uint8_t i = 0; i < count; ++i) {
    // Sample k carries x = k (0.1 mm LSB) so that tests can see which index is where.
    m.samples[i].x = static_cast<int32_t>(first + i);
  }
  return m;
}

}  // namespace

TEST(FwSetpoints, CreditCountsHeldSamples) {
  fw_setpoints sp;
  fw_sp_reset(&sp);
  EXPECT_EQ(fw_sp_next_index(&sp), 0u);
  EXPECT_EQ(fw_sp_free_slots(&sp), FW_SETPOINT_CAPACITY);
  uint8_t stored = 0;
  auto f = frame(0, 10);
  EXPECT_EQ(fw_sp_push(&sp, &f, &stored), FW_SP_OK);
  EXPECT_EQ(stored, 10);
  EXPECT_EQ(fw_sp_next_index(&sp), 10u);               // next wanted: 10
  EXPECT_EQ(fw_sp_free_slots(&sp), FW_SETPOINT_CAPACITY - 10u);  // 32 - 10 = 22
}

TEST(FwSetpoints, OverlapIgnoresDuplicatesAndKeepsTheRest) {
  fw_setpoints sp;
  fw_sp_reset(&sp);
  uint8_t stored = 0;
  auto a = frame(0, 10);
  fw_sp_push(&sp, &a, &stored);
  auto b = frame(5, 10);  // 5..14: 5..9 duplicates, 10..14 new
  EXPECT_EQ(fw_sp_push(&sp, &b, &stored), FW_SP_OK);
  EXPECT_EQ(stored, 5);
  EXPECT_EQ(fw_sp_next_index(&sp), 15u);
  for (uint32_t k = 0; k < 15; ++k) {
    ASSERT_NE(fw_sp_get(&sp, k), nullptr);
    EXPECT_EQ(fw_sp_get(&sp, k)->x, static_cast<int32_t>(k));
  }
  auto dup = frame(0, 3);  // all duplicates
  EXPECT_EQ(fw_sp_push(&sp, &dup, &stored), FW_SP_OK);
  EXPECT_EQ(stored, 0);
}

TEST(FwSetpoints, GapDropsTheFrameAndReportsOncePerGap) {
  fw_setpoints sp;
  fw_sp_reset(&sp);
  uint8_t stored = 0;
  auto a = frame(0, 10);
  fw_sp_push(&sp, &a, &stored);
  auto g1 = frame(20, 5);
  EXPECT_EQ(fw_sp_push(&sp, &g1, &stored), FW_SP_GAP);
  auto g2 = frame(25, 5);
  EXPECT_EQ(fw_sp_push(&sp, &g2, &stored), FW_SP_GAP_AGAIN);  // same gap: no second event
  EXPECT_EQ(fw_sp_next_index(&sp), 10u);                       // nothing stored
  auto fill = frame(10, 10);
  EXPECT_EQ(fw_sp_push(&sp, &fill, &stored), FW_SP_OK);
  EXPECT_EQ(fw_sp_next_index(&sp), 20u);
  auto g3 = frame(31, 1);
  EXPECT_EQ(fw_sp_push(&sp, &g3, &stored), FW_SP_GAP);  // a new gap is reported again
}

TEST(FwSetpoints, FullBufferStoresWhatFitsAndEndNeedsTheLastSample) {
  fw_setpoints sp;
  fw_sp_reset(&sp);
  uint8_t stored = 0;
  for (uint32_t k = 0; k < 30; k += 10) {
    auto f = frame(k, 10);
    fw_sp_push(&sp, &f, &stored);
  }
  // 30 held, 2 free: 30..39 flagged END stores 30, 31 only; END is not taken.
  auto f = frame(30, 10, 10, RL_SPF_END);
  EXPECT_EQ(fw_sp_push(&sp, &f, &stored), FW_SP_OK);
  EXPECT_EQ(stored, 2);
  EXPECT_EQ(fw_sp_free_slots(&sp), 0);
  EXPECT_EQ(sp.end_known, 0);
  fw_sp_release_before(&sp, 12);  // samples 0..11 released
  EXPECT_EQ(sp.base_index, 12u);
  EXPECT_EQ(fw_sp_free_slots(&sp), 12);
  EXPECT_EQ(fw_sp_get(&sp, 11), nullptr);
  EXPECT_EQ(fw_sp_push(&sp, &f, &stored), FW_SP_OK);  // resent: 32..39 stored
  EXPECT_EQ(stored, 8);
  EXPECT_EQ(sp.end_known, 1);
  EXPECT_EQ(sp.end_index, 39u);
  // Past the end nothing more is stored.
  auto after = frame(40, 2);
  EXPECT_EQ(fw_sp_push(&sp, &after, &stored), FW_SP_OK);
  EXPECT_EQ(stored, 0);
  // The ring wrapped: indices are still found by value.
  for (uint32_t k = 12; k < 40; ++k) EXPECT_EQ(fw_sp_get(&sp, k)->x, static_cast<int32_t>(k));
}

TEST(FwSetpoints, PeriodMustBeInRangeAndConstant) {
  fw_setpoints sp;
  fw_sp_reset(&sp);
  uint8_t stored = 0;
  auto zero = frame(0, 2, 0);
  EXPECT_EQ(fw_sp_push(&sp, &zero, &stored), FW_SP_BAD_PERIOD);
  auto big = frame(0, 2, 1001);
  EXPECT_EQ(fw_sp_push(&sp, &big, &stored), FW_SP_BAD_PERIOD);
  auto ok = frame(0, 2, 1000);
  EXPECT_EQ(fw_sp_push(&sp, &ok, &stored), FW_SP_OK);
  auto changed = frame(2, 2, 20);
  EXPECT_EQ(fw_sp_push(&sp, &changed, &stored), FW_SP_BAD_PERIOD);
  EXPECT_EQ(fw_sp_next_index(&sp), 2u);
}

TEST(FwHermite, ExactForCubics) {
  // Any cubic p(t) = c0 + c1 t + c2 t^2 + c3 t^3 is reproduced exactly from p, pdot at the
  // ends of [0, h] (Hermite interpolation has cubic precision). Random cubics, fixed seed.
  std::mt19937 rng(20261212u);
  std::uniform_real_distribution<double> c(-2.0, 2.0);
  for (int trial = 0; trial < 200; ++trial) {
    const double c0 = c(rng), c1 = c(rng), c2 = c(rng), c3 = c(rng);
    const double h = 0.02 + 0.1 * std::abs(c(rng));
    auto p = [&](double t) { return c0 + c1 * t + c2 * t * t + c3 * t * t * t; };
    auto v = [&](double t) { return c1 + 2 * c2 * t + 3 * c3 * t * t; };
    for (double u = 0.0; u <= 1.0; u += 0.125) {
      float off = 0, vel = 0;
      fw_hermite(static_cast<float>(p(h) - p(0)), static_cast<float>(v(0)),
                 static_cast<float>(v(h)), static_cast<float>(h), static_cast<float>(u), &off, &vel);
      EXPECT_NEAR(p(0) + off, p(u * h), 2e-6) << "trial " << trial << " u " << u;
      EXPECT_NEAR(vel, v(u * h), 2e-5) << "trial " << trial << " u " << u;
    }
  }
}

TEST(FwHermite, FixedPointSamplesAndLinearAcceleration) {
  // Samples 0.1 s apart: x 1.0000 m -> 1.0600 m, vx 0.5 -> 0.7 m/s, ax 1.0 -> 3.0 m/s^2.
  // The cubic through them: p = 1 + 0.5 t + c2 t^2 + c3 t^3 with
  //   c2 h^2 + c3 h^3 = 0.06 - 0.05 = 0.01,  2 c2 h + 3 c3 h^2 = 0.2
  //   -> c3 = (0.2 h - 2*0.01) / h^3 = 0 / 0.001 = 0, c2 = 0.01 / 0.01 = 1.
  // So p(t) = 1 + 0.5 t + t^2: at u = 0.5 (t = 0.05) p = 1.0275, pdot = 0.6;
  // the acceleration is interpolated linearly: (1 + 3)/2 = 2.0 m/s^2.
  rl_setpoint a{10000, 0, 5000, 0, 1000, 0};
  rl_setpoint b{10600, 0, 7000, 0, 3000, 0};
  fw_ref r;
  fw_sp_interpolate(&a, &b, 0.1f, 0.5f, &r);
  EXPECT_NEAR(r.p[0], 1.0275, 1e-6);
  EXPECT_NEAR(r.v[0], 0.6, 1e-5);
  EXPECT_NEAR(r.a[0], 2.0, 1e-6);
  fw_sp_interpolate(&a, &b, 0.1f, 0.25f, &r);
  EXPECT_NEAR(r.a[0], 0.75 * 1.0 + 0.25 * 3.0, 1e-6);  // 1.5
  EXPECT_NEAR(r.p[1], 0.0, 1e-9);
}

TEST(FwHermite, PositionsFarFromTheOriginKeepTheirResolution) {
  // 1 km out (1e7 LSB) the float p0 has 61 um spacing, but the offset is computed from the
  // integer difference: a 0.3 mm step interpolates to 0.15 mm at u = 0.5 (linear motion).
  rl_setpoint a{10000000, 0, 0, 0, 0, 0};
  rl_setpoint b{10000003, 0, 0, 0, 0, 0};
  fw_ref r;
  fw_sp_interpolate(&a, &b, 0.01f, 0.5f, &r);
  EXPECT_NEAR(r.p[0] - 1000.0f, 0.00015f, 7e-5);
  EXPECT_NEAR(r.v[0], 0.0003 * 1.5 / 0.01, 1e-4);  // dp h01'(0.5)/h = 0.0003 * 1.5 / 0.01
}
