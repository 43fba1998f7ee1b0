// The motor driver stage (see motor_driver.hpp).
#include "ground/motor_driver.hpp"

#include <algorithm>
#include <cmath>

namespace ground {

double MotorDriver::output_v(double command_v, bool* saturated) const {
  const double v = supply_voltage_v;
  double u = std::clamp(command_v, -v, v);
  if (saturated) *saturated = u != command_v;
  if (pwm_bits) {
    // Sign-magnitude bridge: q duty steps in each direction, rounded to the nearest.
    const double q = static_cast<double>((1u << *pwm_bits) - 1u);
    u = std::round(u / v * q) / q * v;
  }
  if (deadband_v > 0 && std::fabs(u) < deadband_v) u = 0;
  return u;
}

}  // namespace ground
