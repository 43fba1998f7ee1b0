/* Float helpers shared by the firmware modules. */
#include "firmware/fw_math.h"

float fw_wrap_angle(float a) {
  /* Callers pass sums of wrapped angles and small increments: two corrections suffice,
   * and a non-finite value (never produced by the firmware) falls through unchanged. */
  if (a > FW_PI) {
    a -= FW_TWO_PI;
    if (a > FW_PI) {
      a -= FW_TWO_PI;
    }
  } else if (a <= -FW_PI) {
    a += FW_TWO_PI;
    if (a <= -FW_PI) {
      a += FW_TWO_PI;
    }
  }
  return a;
}

float fw_clampf(float x, float lo, float hi) {
  if (x < lo) {
    return lo;
  }
  if (x > hi) {
    return hi;
  }
  return x;
}

float fw_absf(float x) {
  return x < 0.0f ? -x : x;
}

float fw_saturate(float u, float limit, uint8_t* clipped) {
  if (u > limit) {
    *clipped = 1u;
    return limit;
  }
  if (u < -limit) {
    *clipped = 1u;
    return -limit;
  }
  if (u != u) { /* NaN: command nothing rather than something undefined */
    *clipped = 1u;
    return 0.0f;
  }
  return u;
}

uint8_t fw_saturate_pair(float u[2], float limit) {
  const float a0 = fw_absf(u[0]);
  const float a1 = fw_absf(u[1]);
  const float peak = a0 > a1 ? a0 : a1;
  if (u[0] != u[0] || u[1] != u[1]) { /* NaN: command nothing rather than something undefined */
    u[0] = 0.0f;
    u[1] = 0.0f;
    return 1u;
  }
  if (peak <= limit) {
    return 0u;
  }
  {
    const float k = limit / peak; /* peak > limit > 0: finite, in (0, 1) */
    u[0] *= k;
    u[1] *= k;
    /* The larger one lands on the limit exactly (k * peak may round a hair above it). */
    u[0] = fw_clampf(u[0], -limit, limit);
    u[1] = fw_clampf(u[1], -limit, limit);
    return 1u;
  }
}

int16_t fw_to_i16(float x) {
  if (!(x == x)) {
    return 0;
  }
  if (x >= 32767.0f) {
    return (int16_t)32767;
  }
  if (x <= -32768.0f) {
    return (int16_t)-32768;
  }
  return (int16_t)(x >= 0.0f ? x + 0.5f : x - 0.5f);
}

int32_t fw_to_i32(float x) {
  /* 2147483520 is the largest float below 2^31. */
  if (!(x == x)) {
    return 0;
  }
  if (x >= 2147483520.0f) {
    return (int32_t)2147483520L;
  }
  if (x <= -2147483520.0f) {
    return -(int32_t)2147483520L;
  }
  return (int32_t)(x >= 0.0f ? x + 0.5f : x - 0.5f);
}

int32_t fw_diff_i32(int32_t a, int32_t b) {
  /* int32 -> uint32 is defined (modulo 2^32); the way back is rebuilt arithmetically. */
  const uint32_t d = (uint32_t)a - (uint32_t)b;
  if (d <= 0x7FFFFFFFul) {
    return (int32_t)d;
  }
  return -(int32_t)(~d) - 1;
}

int fw_time_reached(uint32_t now, uint32_t deadline) {
  return (uint32_t)(now - deadline) < 0x80000000ul;
}

void fw_mat2_mul(const fw_mat2* a, const fw_mat2* b, fw_mat2* out) {
  const float c11 = a->a11 * b->a11 + a->a12 * b->a21;
  const float c12 = a->a11 * b->a12 + a->a12 * b->a22;
  const float c21 = a->a21 * b->a11 + a->a22 * b->a21;
  const float c22 = a->a21 * b->a12 + a->a22 * b->a22;
  out->a11 = c11;
  out->a12 = c12;
  out->a21 = c21;
  out->a22 = c22;
}

void fw_mat2_tmul(const fw_mat2* a, const fw_mat2* b, fw_mat2* out) {
  const float c11 = a->a11 * b->a11 + a->a21 * b->a21;
  const float c12 = a->a11 * b->a12 + a->a21 * b->a22;
  const float c21 = a->a12 * b->a11 + a->a22 * b->a21;
  const float c22 = a->a12 * b->a12 + a->a22 * b->a22;
  out->a11 = c11;
  out->a12 = c12;
  out->a21 = c21;
  out->a22 = c22;
}

void fw_mat2_transpose(const fw_mat2* a, fw_mat2* out) {
  const float t = a->a12;
  out->a11 = a->a11;
  out->a12 = a->a21;
  out->a21 = t;
  out->a22 = a->a22;
}

void fw_mat2_add(const fw_mat2* a, const fw_mat2* b, fw_mat2* out) {
  out->a11 = a->a11 + b->a11;
  out->a12 = a->a12 + b->a12;
  out->a21 = a->a21 + b->a21;
  out->a22 = a->a22 + b->a22;
}

void fw_mat2_scale(const fw_mat2* a, float k, fw_mat2* out) {
  out->a11 = k * a->a11;
  out->a12 = k * a->a12;
  out->a21 = k * a->a21;
  out->a22 = k * a->a22;
}

void fw_mat2_vec(const fw_mat2* a, const float x[2], float out[2]) {
  const float y0 = a->a11 * x[0] + a->a12 * x[1];
  const float y1 = a->a21 * x[0] + a->a22 * x[1];
  out[0] = y0;
  out[1] = y1;
}

void fw_mat2_tvec(const fw_mat2* a, const float x[2], float out[2]) {
  const float y0 = a->a11 * x[0] + a->a21 * x[1];
  const float y1 = a->a12 * x[0] + a->a22 * x[1];
  out[0] = y0;
  out[1] = y1;
}
