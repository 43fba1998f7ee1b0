// Sensor models of the emulated robot: quadrature wheel encoders and an INS, with noise from a
// seeded generator so that every run is reproducible.
//
// Reproducibility across standard libraries: std::mt19937_64's output sequence is fixed by
// the C++ standard, but std::uniform_real_distribution and std::normal_distribution are not
// (libstdc++ and libc++ give different numbers for the same engine). Rng therefore builds its
// distributions itself: uniform doubles from the top 53 bits, normal deviates by Box-Muller.
#pragma once

#include <cstdint>
#include <random>

#include "ground/jsonconf.hpp"
#include "ground/plant.hpp"

namespace ground {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}

  std::uint64_t next_u64() { return engine_(); }
  // Uniform in [0, 1): (x >> 11) * 2^-53, every double of that grid equally likely.
  double uniform();
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Standard normal by Box-Muller: with u1 in (0, 1], u2 in [0, 1),
  // z0 = sqrt(-2 ln u1) cos(2 pi u2), z1 = sqrt(-2 ln u1) sin(2 pi u2); z1 is kept for the
  // next call.
  double gaussian();
  double gaussian(double mean, double stddev) { return mean + stddev * gaussian(); }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0;
};

// A quadrature encoder on a wheel (or on the motor shaft, counted per wheel revolution):
// counts = floor(angle * cpr / (2 pi) + phase), exactly quantised, wrapping like a 32-bit
// hardware counter.
class QuadratureEncoder {
 public:
  // phase in [0, 1): where the first count edge lies, as a fraction of a count.
  // @throws ConfigError for cpr == 0 or a phase outside [0, 1).
  explicit QuadratureEncoder(std::uint32_t counts_per_rev, double phase = 0.0);
  std::int32_t counts(double wheel_angle_rad) const;
  std::uint32_t counts_per_rev() const { return cpr_; }
  // [rad] one count.
  double resolution_rad() const;

 private:
  std::uint32_t cpr_;
  double phase_;
};

struct EncoderCounts {
  std::int32_t left = 0;
  std::int32_t right = 0;
};
// Counts of the motor-side angles (Plant::encoder_angle_*_rad: the wheel angles unless the
// gearbox has play).
EncoderCounts read_encoders(const Plant& plant, const QuadratureEncoder& left,
                            const QuadratureEncoder& right);

struct InsParams {
  double yaw_noise_std_rad = 0;         // [rad] white noise on the yaw reading
  double yaw_offset_rad = 0;            // [rad] constant yaw error (INS frame vs world)
  double yaw_drift_radps = 0;           // [rad/s] yaw error growing with plant time
  double yaw_rate_noise_std_radps = 0;  // [rad/s] white noise on the gyro
  double yaw_rate_bias_radps = 0;       // [rad/s] gyro bias
  double accel_noise_std_mps2 = 0;      // [m/s^2] white noise on each accelerometer axis
  double sensor_offset_m = 0;           // [m] INS mounted this far ahead of the axle midpoint
  // The INS stops answering (valid = 0) from plant time dropout_start_s for dropout_s seconds
  // (0: never), then answers again in the same frame.
  double dropout_start_s = 0;  // [s]
  double dropout_s = 0;        // [s]

  static const jsonconf::Table<InsParams>& table();  // all optional, defaults above
};

// Same field names, types and order as the firmware's fw_ins_reading (firmware/hal.h), so the
// emulator can copy it field by field (tests check the layout matches).
struct InsReading {
  float yaw_rad;         // [rad] any branch
  float yaw_rate_radps;  // [rad/s] gyro z
  float ax_mps2;         // [m/s^2] body-frame forward
  float ay_mps2;         // [m/s^2] body-frame lateral (left)
  std::uint8_t valid;    // 1: fresh reading
};

class Ins {
 public:
  Ins(const InsParams& params, std::uint64_t seed) : params_(params), rng_(seed) {}
  // The accelerometer integrates, as a strapdown IMU does (its output is delta-v over the
  // sample): one plant step of dt seconds from `before` to `after` adds the body-frame velocity
  // change of the sensor point x_s ahead of A, whose body-frame velocity is (v, v_y + x_s omega):
  //   dV_x = (v' - v) - integral omega (v_y + x_s omega) dt,
  //   dV_y = (v_y' - v_y) + x_s (omega' - omega) + integral omega v dt
  // (the rates' changes exact, the products by the trapezoid over the step). Call it after every
  // plant step, in order, so that the steps between two readings add up to the sample.
  void integrate(const PlantState& before, const PlantState& after, double dt);
  // yaw = theta + offset + drift t + noise; yaw_rate = omega + bias + noise (both at the
  // instant); (ax, ay) = the mean body-frame acceleration over the sample, (dV_x, dV_y) / T with
  // T the plant time integrated since the last reading, + noise (the instantaneous
  // plant.body_accel_mps2(sensor_offset) when no plant step was integrated since: the first
  // reading, or a model driven without integrate()); valid = 1, except within the dropout
  // window [dropout_start_s, dropout_start_s + dropout_s) of plant time: valid = 0 and every
  // value 0 (the noise is drawn all the same, so the readings after it are those of the same
  // scenario without the dropout). Each reading starts a new sample.
  InsReading read(const Plant& plant);
  const InsParams& params() const { return params_; }

 private:
  InsParams params_;
  Rng rng_;
  double dv_x_ = 0, dv_y_ = 0;  // [m/s] body-frame velocity change since the last reading
  double sample_s_ = 0;         // [s] plant time integrated since the last reading
};

}  // namespace ground
