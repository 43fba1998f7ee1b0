// The motor driver between the firmware's commanded volts and the motor terminals: an H-bridge
// fed by a battery, driven by the microcontroller's PWM. Pure functions of their arguments.
//
// Each wheel's command u_cmd [V] (what hal_set_motor_volts asked for) becomes a duty cycle
// at the nominal supply V (supply_voltage_v), in this order:
//   1. saturation:   u = clamp(u_cmd, -V, +V)                       (duty |D| <= 1)
//   2. PWM:          D = round(u / V * q) / q,  q = 2^pwm_bits - 1   (pwm_bits absent: D = u / V)
//   3. deadband:     D = 0 when |D V| < deadband_v                   (the driver does not switch
//                    for shorter pulses; above it the output is the command, not offset)
//   4. battery sag:  terminal volts u_i = D_i V_bus with the bus voltage
//        V_bus = V - R_b I_b,   I_b = sum_i D_i i_i,   i_i = (D_i V_bus - e_i) / R_a,
//      e_i = N K_b,i omega_motor,i the back-emf. I_b is linear in V_bus, so
//        V_bus = (V + R_b sum_i D_i e_i / R_a) / (1 + R_b sum_i D_i^2 / R_a)
//      exactly (no iteration). V is the battery's open-circuit voltage; when the motors brake
//      (D_i e_i > D_i^2 V_bus) I_b < 0 and V_bus > V: the bridge regenerates into the battery.
//      Power: V I_b = R_b I_b^2 + sum_i u_i i_i at every instant.
// With every field at its default (no PWM quantisation, no deadband, R_b = 0) the output is
// the saturated command alone, computed exactly as before these effects existed.
#pragma once

#include <optional>

namespace ground {

struct MotorDriver {
  double supply_voltage_v = 0;        // [V] V: nominal supply, open-circuit battery voltage
  double deadband_v = 0;              // [V] commands below this give no output
  std::optional<int> pwm_bits;        // [bits] duty resolution per polarity (absent: exact)
  double battery_resistance_ohm = 0;  // [ohm] R_b, battery and wiring

  // Steps 1-3 at the nominal supply: the volts the bridge would give with a stiff supply.
  // `saturated` (optional) is set when step 1 clipped the command.
  double output_v(double command_v, bool* saturated = nullptr) const;
  // Step 4: the bus voltage for duties d_left, d_right (output_v / V) and back-emfs e_left,
  // e_right [V] of motors with armature resistance ra_ohm. Equal to V when R_b = 0.
  // (Numerator and denominator of the formula above times R_a: one division.)
  double bus_voltage_v(double d_left, double d_right, double e_left, double e_right,
                       double ra_ohm) const {
    if (battery_resistance_ohm <= 0) return supply_voltage_v;
    const double rb = battery_resistance_ohm;
    return (supply_voltage_v * ra_ohm + rb * (d_left * e_left + d_right * e_right)) /
           (ra_ohm + rb * (d_left * d_left + d_right * d_right));
  }
  bool has_pwm_or_deadband() const { return pwm_bits.has_value() || deadband_v > 0; }
};

}  // namespace ground
