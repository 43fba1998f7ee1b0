// Sensor models: reproducible random numbers, encoders, INS.
#include "ground/sensors.hpp"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

namespace ground {

double Rng::uniform() {
  return static_cast<double>(engine_() >> 11) * 0x1.0p-53;
}

double Rng::gaussian() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  const double u1 = 1.0 - uniform();  // (0, 1]: log stays finite
  const double u2 = uniform();
  const double radius = std::sqrt(-2.0 * std::log(u1));
  const double angle = 2.0 * std::numbers::pi * u2;
  spare_ = radius * std::sin(angle);
  has_spare_ = true;
  return radius * std::cos(angle);
}

QuadratureEncoder::QuadratureEncoder(std::uint32_t cpr, double phase) : cpr_(cpr), phase_(phase) {
  if (cpr == 0) throw ConfigError("encoder: counts per revolution must be > 0");
  if (!(phase >= 0.0 && phase < 1.0)) {
    throw ConfigError(fmt::format("encoder: phase = {} is out of range [0, 1)", phase));
  }
}

std::int32_t QuadratureEncoder::counts(double angle) const {
  const double c =
      std::floor(angle * static_cast<double>(cpr_) / (2.0 * std::numbers::pi) + phase_);
  // A 32-bit hardware counter wraps: reduce modulo 2^32 (well-defined through uint32_t).
  const auto wide = static_cast<std::int64_t>(std::fmod(c, 4294967296.0));
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(wide));
}

double QuadratureEncoder::resolution_rad() const {
  return 2.0 * std::numbers::pi / static_cast<double>(cpr_);
}

EncoderCounts read_encoders(const Plant& plant, const QuadratureEncoder& left,
                            const QuadratureEncoder& right) {
  // The encoders sit on the motor shafts: they see the motor side of any gearbox play.
  return {left.counts(plant.encoder_angle_left_rad()),
          right.counts(plant.encoder_angle_right_rad())};
}

const jsonconf::Table<InsParams>& InsParams::table() {
  static const jsonconf::Table<InsParams> t = [] {
    using P = InsParams;
    jsonconf::Table<P> r;
    r.field("yaw_noise_std_rad", &P::yaw_noise_std_rad)
        .unit("rad")
        .range(0, 1)
        .def()
        .doc("white noise on the yaw reading (standard deviation)");
    r.field("yaw_offset_rad", &P::yaw_offset_rad)
        .unit("rad")
        .range(-4, 4)
        .def()
        .doc("constant yaw error");
    r.field("yaw_drift_radps", &P::yaw_drift_radps)
        .unit("rad/s")
        .range(-1, 1)
        .def()
        .doc("yaw error growing with time");
    r.field("yaw_rate_noise_std_radps", &P::yaw_rate_noise_std_radps)
        .unit("rad/s")
        .range(0, 10)
        .def()
        .doc("white noise on the yaw rate (standard deviation)");
    r.field("yaw_rate_bias_radps", &P::yaw_rate_bias_radps)
        .unit("rad/s")
        .range(-1, 1)
        .def()
        .doc("gyro bias");
    r.field("accel_noise_std_mps2", &P::accel_noise_std_mps2)
        .unit("m/s^2")
        .range(0, 100)
        .def()
        .doc("white noise on each accelerometer axis (standard deviation)");
    r.field("sensor_offset_m", &P::sensor_offset_m)
        .unit("m")
        .range(-1, 1)
        .def()
        .doc("INS position ahead of the axle midpoint");
    r.field("dropout_start_s", &P::dropout_start_s)
        .unit("s")
        .range(0, 1e6)
        .def()
        .doc("plant time the INS stops answering (with dropout_s > 0)");
    r.field("dropout_s", &P::dropout_s)
        .unit("s")
        .range(0, 1e6)
        .def()
        .doc("how long the INS gives no reading (valid = 0); 0: never");
    return r;
  }();
  return t;
}

void Ins::integrate(const PlantState& before, const PlantState& after, double dt) {
  const double xs = params_.sensor_offset_m;
  const double w0 = before.omega_radps, w1 = after.omega_radps;
  const double cross_x =
      0.5 * dt * (w0 * (before.lateral_mps + xs * w0) + w1 * (after.lateral_mps + xs * w1));
  const double cross_y = 0.5 * dt * (w0 * before.v_mps + w1 * after.v_mps);
  dv_x_ += (after.v_mps - before.v_mps) - cross_x;
  dv_y_ += (after.lateral_mps - before.lateral_mps) + xs * (w1 - w0) + cross_y;
  sample_s_ += dt;
}

InsReading Ins::read(const Plant& plant) {
  const PlantState& s = plant.state();
  const InsParams& p = params_;
  // Draw in a fixed order so a given seed always gives the same readings.
  const double n_yaw = rng_.gaussian(0.0, p.yaw_noise_std_rad);
  const double n_rate = rng_.gaussian(0.0, p.yaw_rate_noise_std_radps);
  const double n_ax = rng_.gaussian(0.0, p.accel_noise_std_mps2);
  const double n_ay = rng_.gaussian(0.0, p.accel_noise_std_mps2);
  // The mean over the sample; the instant's when none was integrated (the first reading).
  const Eigen::Vector2d acc = sample_s_ > 0 ? Eigen::Vector2d(dv_x_ / sample_s_, dv_y_ / sample_s_)
                                            : plant.body_accel_mps2(p.sensor_offset_m);
  dv_x_ = dv_y_ = sample_s_ = 0;
  InsReading r;
  r.yaw_rad = static_cast<float>(s.theta_rad + p.yaw_offset_rad +
                                 p.yaw_drift_radps * plant.time_s() + n_yaw);
  r.yaw_rate_radps = static_cast<float>(s.omega_radps + p.yaw_rate_bias_radps + n_rate);
  r.ax_mps2 = static_cast<float>(acc.x() + n_ax);
  r.ay_mps2 = static_cast<float>(acc.y() + n_ay);
  r.valid = 1;
  if (p.dropout_s > 0 && plant.time_s() >= p.dropout_start_s &&
      plant.time_s() < p.dropout_start_s + p.dropout_s) {
    r = InsReading{0.0f, 0.0f, 0.0f, 0.0f, 0};
  }
  return r;
}

}  // namespace ground
