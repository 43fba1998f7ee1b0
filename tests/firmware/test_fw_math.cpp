// Pure helpers: angle wrap, saturating conversions, wrap-safe counters and clock.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "firmware/fw_math.h"
#include "robotlink/messages.h"

TEST(FwMath, WireScalesMatchTheCodecHeader) {
  // The firmware restates the wire LSBs as float constants (no double in the firmware).
  EXPECT_EQ(FW_POS_LSB_M, static_cast<float>(RL_POS_LSB_M));
  EXPECT_EQ(FW_VEL_LSB_MPS, static_cast<float>(RL_VEL_LSB_MPS));
  EXPECT_EQ(FW_ACC_LSB_MPS2, static_cast<float>(RL_ACC_LSB_MPS2));
  EXPECT_EQ(FW_ANGLE_LSB_RAD, static_cast<float>(RL_ANGLE_LSB_RAD));
  EXPECT_EQ(FW_RATE_LSB_RADPS, static_cast<float>(RL_RATE_LSB_RADPS));
  EXPECT_EQ(FW_WHEEL_LSB_RADPS, static_cast<float>(RL_WHEEL_LSB_RADPS));
  EXPECT_EQ(FW_VOLT_LSB_V, static_cast<float>(RL_VOLT_LSB_V));
  EXPECT_EQ(FW_ERR_LSB_M, static_cast<float>(RL_ERR_LSB_M));
}

TEST(FwMath, WrapAngleIntoHalfOpenInterval) {
  EXPECT_FLOAT_EQ(fw_wrap_angle(0.5f), 0.5f);
  EXPECT_FLOAT_EQ(fw_wrap_angle(FW_PI), FW_PI);              // pi stays (interval is (-pi, pi])
  EXPECT_FLOAT_EQ(fw_wrap_angle(-FW_PI), FW_PI);             // -pi maps to pi
  EXPECT_NEAR(fw_wrap_angle(4.0f), 4.0f - FW_TWO_PI, 1e-6);  // 4 - 2 pi = -2.2832
  EXPECT_NEAR(fw_wrap_angle(-10.0f), -10.0f + 2 * FW_TWO_PI, 1e-5);  // 2.5664
}

TEST(FwMath, SaturatingRoundingConversions) {
  EXPECT_EQ(fw_to_i16(1.5f), 2);  // half away from zero
  EXPECT_EQ(fw_to_i16(-1.5f), -2);
  EXPECT_EQ(fw_to_i16(1.49f), 1);
  EXPECT_EQ(fw_to_i16(40000.0f), 32767);
  EXPECT_EQ(fw_to_i16(-40000.0f), -32768);
  EXPECT_EQ(fw_to_i16(std::numeric_limits<float>::quiet_NaN()), 0);
  EXPECT_EQ(fw_to_i32(-2.5f), -3);
  EXPECT_EQ(fw_to_i32(1e12f), 2147483520);
  EXPECT_EQ(fw_to_i32(std::numeric_limits<float>::infinity()), 2147483520);
}

TEST(FwMath, SaturateFlagsClipping) {
  uint8_t clipped = 0;
  EXPECT_FLOAT_EQ(fw_saturate(3.0f, 12.0f, &clipped), 3.0f);
  EXPECT_EQ(clipped, 0);
  EXPECT_FLOAT_EQ(fw_saturate(-13.0f, 12.0f, &clipped), -12.0f);
  EXPECT_EQ(clipped, 1);
  clipped = 0;
  EXPECT_FLOAT_EQ(fw_saturate(std::numeric_limits<float>::quiet_NaN(), 12.0f, &clipped), 0.0f);
  EXPECT_EQ(clipped, 1);
}

TEST(FwMath, SaturatePairKeepsTheDirection) {
  // Within the limit: untouched, not counted.
  float u[2] = {11.0f, -12.0f};
  EXPECT_EQ(fw_saturate_pair(u, 12.0f), 0);
  EXPECT_FLOAT_EQ(u[0], 11.0f);
  EXPECT_FLOAT_EQ(u[1], -12.0f);
  // One wheel over: both scaled by 12/18, so the ratio (the direction of the common and
  // differential parts) is kept; clipping each on its own would have given (12, 6), a ratio of
  // 2 instead of 1.5, i.e. a different turn.
  float w[2] = {18.0f, 12.0f};
  EXPECT_EQ(fw_saturate_pair(w, 12.0f), 1);
  EXPECT_FLOAT_EQ(w[0], 12.0f);
  EXPECT_FLOAT_EQ(w[1], 8.0f);
  // Opposite signs, the right one larger: the spin keeps its sense and its share.
  float z[2] = {-6.0f, 24.0f};
  EXPECT_EQ(fw_saturate_pair(z, 12.0f), 1);
  EXPECT_FLOAT_EQ(z[0], -3.0f);
  EXPECT_FLOAT_EQ(z[1], 12.0f);
  EXPECT_NEAR((z[1] + z[0]) / (z[1] - z[0]), (24.0f - 6.0f) / (24.0f + 6.0f), 1e-6);
  // Never above the limit, whatever the rounding of the factor.
  for (float a = 12.0f; a < 5000.0f; a = a * 1.37f + 0.01f) {
    float q[2] = {a, -0.3f * a};
    EXPECT_EQ(fw_saturate_pair(q, 12.0f), a > 12.0f ? 1 : 0);
    EXPECT_LE(std::fabs(q[0]), 12.0f);
    EXPECT_LE(std::fabs(q[1]), 12.0f);
    EXPECT_NEAR(q[1] / q[0], -0.3f, 1e-6);
  }
  // A NaN in either: 0 V on both, counted.
  float n[2] = {3.0f, std::numeric_limits<float>::quiet_NaN()};
  EXPECT_EQ(fw_saturate_pair(n, 12.0f), 1);
  EXPECT_FLOAT_EQ(n[0], 0.0f);
  EXPECT_FLOAT_EQ(n[1], 0.0f);
}

TEST(FwMath, CounterDifferenceAcrossInt32Wrap) {
  // INT32_MIN is one count after INT32_MAX on a wrapping quadrature counter.
  EXPECT_EQ(fw_diff_i32(std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::max()),
            1);
  EXPECT_EQ(fw_diff_i32(std::numeric_limits<int32_t>::max(), std::numeric_limits<int32_t>::min()),
            -1);
  EXPECT_EQ(fw_diff_i32(100, 250), -150);
}

TEST(FwMath, ClockReachedAcrossUint32Wrap) {
  EXPECT_TRUE(fw_time_reached(1000u, 1000u));
  EXPECT_FALSE(fw_time_reached(999u, 1000u));
  // Deadline 0x00000010 set just before the wrap: not reached at 0xFFFFFFF0, reached at 0x20.
  EXPECT_FALSE(fw_time_reached(0xFFFFFFF0u, 0x00000010u));
  EXPECT_TRUE(fw_time_reached(0x00000020u, 0x00000010u));
  EXPECT_TRUE(fw_time_reached(0x00000010u, 0xFFFFFFF0u));
}

TEST(FwMath, Mat2Algebra) {
  // [[1,2],[3,4]] [[0,1],[1,0]] = [[2,1],[4,3]];  [[1,2],[3,4]]^T [[0,1],[1,0]] = [[3,1],[4,2]]
  const fw_mat2 a{1, 2, 3, 4};
  const fw_mat2 p{0, 1, 1, 0};
  fw_mat2 c;
  fw_mat2_mul(&a, &p, &c);
  EXPECT_FLOAT_EQ(c.a11, 2);
  EXPECT_FLOAT_EQ(c.a12, 1);
  EXPECT_FLOAT_EQ(c.a21, 4);
  EXPECT_FLOAT_EQ(c.a22, 3);
  fw_mat2_tmul(&a, &p, &c);
  EXPECT_FLOAT_EQ(c.a11, 3);
  EXPECT_FLOAT_EQ(c.a12, 1);
  EXPECT_FLOAT_EQ(c.a21, 4);
  EXPECT_FLOAT_EQ(c.a22, 2);
  fw_mat2 t = a;
  fw_mat2_mul(&t, &p, &t);  // in place
  EXPECT_FLOAT_EQ(t.a11, 2);
  EXPECT_FLOAT_EQ(t.a22, 3);
  fw_mat2_transpose(&a, &t);
  EXPECT_FLOAT_EQ(t.a12, 3);
  EXPECT_FLOAT_EQ(t.a21, 2);
  float x[2] = {1, -1};
  float y[2];
  fw_mat2_vec(&a, x, y);  // (1-2, 3-4)
  EXPECT_FLOAT_EQ(y[0], -1);
  EXPECT_FLOAT_EQ(y[1], -1);
  fw_mat2_tvec(&a, x, y);  // (1-3, 2-4)
  EXPECT_FLOAT_EQ(y[0], -2);
  EXPECT_FLOAT_EQ(y[1], -2);
}
