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
    const double q = std::ldexp(1.0, *pwm_bits) - 1.0;
    u = std::round(u / v * q) / q * v;
  }
  if (deadband_v > 0 && std::fabs(u) < deadband_v) u = 0;
  return u;
}

double MotorDriver::bus_voltage_v(double dl, double dr, double el, double er, double ra) const {
  if (battery_resistance_ohm <= 0) return supply_voltage_v;
  const double rb = battery_resistance_ohm;
  return (supply_voltage_v + rb * (dl * el + dr * er) / ra) / (1.0 + rb * (dl * dl + dr * dr) / ra);
}

}  // namespace ground
