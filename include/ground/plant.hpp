// The robot plant: reduced dynamics of a two-wheeled robot with DC motors (DESIGN.md
// section 3), integrated with RK4. Pure: the time step is an argument.
//
// State: axle midpoint A = (x, y), heading theta (continuous, not wrapped), forward speed v of
// A, yaw rate omega, wheel angles phi_L, phi_R. No slip: A moves along its heading,
//   xdot = v cos theta, ydot = v sin theta, thetadot = omega,
//   omega_R = (v + R omega) / r, omega_L = (v - R omega) / r, phidot = omega_wheel.
// Dynamics (2.4-2.5 with the rotor inertia reflected through the gears):
//   m_eff (vdot) - m d omega^2       = (tau_R + tau_L) / r
//   I_eff (omegadot) + m d v omega   = R (tau_R - tau_L) / r
//   m_eff = m + 2 N^2 J_m / r^2,  I_eff = I_c + m d^2 + 2 N^2 J_m R^2 / r^2
// (the rotor inertia adds kinetic energy N^2 J_m omega_wheel^2 / 2 per wheel; d couples only
// through the body mass m). Wheel torque, per wheel (3.22-3.23, motor constants scaled per side):
//   tau = tau_motor - tau_friction
//   tau_motor    = (N K_T / R_a) u - (N^2 K_T K_b / R_a) omega_wheel,  u = clamp(u_cmd, +-V)
//   tau_friction = tau_c tanh(omega_wheel / w_s) + b omega_wheel
// Coulomb friction is smoothed by tanh over w_s (coulomb_smoothing_radps): odd, smooth, below
// tau_c everywhere, within 1% of it for |omega_wheel| > 2.65 w_s; its slope tau_c / w_s at rest
// bounds the step: RK4 is stable for dt < 2.78 J_w / (tau_c / w_s + b + N^2 K_T K_b / R_a),
// J_w the smallest wheel-space inertia min(m_eff r^2 / 2, I_eff r^2 / (2 R^2)) (about 1e-3
// kg m^2 here, so 1 ms has a wide margin with the defaults). There is no true stiction.
//
// Energy: KE = m_eff v^2 / 2 + I_eff omega^2 / 2 satisfies d KE/dt = sum(tau omega_wheel)
// exactly (the Coriolis matrix is skew), so over any run
//   KE(t) - KE(0) = motor_work - friction_loss,
// with motor_work = integral sum(tau_motor omega_wheel) dt and friction_loss = integral
// sum(tau_friction omega_wheel) dt >= 0, both integrated by the same RK4 step as the state
// (electrical energy integral sum(u i), i = (u - N K_b omega_wheel) / R_a, too).
// Inputs are held constant over a step (zero-order hold).
#pragma once

#include <Eigen/Core>

#include "ground/config.hpp"
#include "ground/jsonconf.hpp"

namespace ground {

// Physical parameters of the simulated robot. May differ from the firmware's RobotConfig.
struct PlantParams {
  double mass_kg = 0;                  // [kg] m (body)
  double inertia_kgm2 = 0;             // [kg m^2] I_c about the centre of mass
  double com_offset_m = 0;             // [m] d, centre of mass ahead of A
  double wheel_radius_m = 0;           // [m] r
  double half_track_m = 0;             // [m] R
  double rotor_inertia_kgm2 = 0;       // [kg m^2] J_m per motor
  double gear_ratio = 1;               // [1] N
  double motor_resistance_ohm = 0;     // [ohm] R_a
  double torque_constant_nm_a = 0;     // [N m/A] K_T
  double backemf_constant_vs_rad = 0;  // [V s/rad] K_b
  double supply_voltage_v = 0;         // [V] |u| <= V
  double left_motor_scale = 1;         // [1] scales K_T and K_b of the left motor
  double right_motor_scale = 1;        // [1] scales K_T and K_b of the right motor
  double coulomb_friction_nm = 0;      // [N m] tau_c per wheel, at the wheel
  double viscous_friction_nms = 0;     // [N m s/rad] b per wheel
  double coulomb_smoothing_radps = 0.05;  // [rad/s] w_s of the tanh

  double effective_mass_kg() const;     // m + 2 N^2 J_m / r^2
  double effective_inertia_kgm2() const;  // I_c + m d^2 + 2 N^2 J_m R^2 / r^2

  // The declared fields (flat JSON object, keys as the member names; friction, scales and
  // smoothing optional with the defaults above).
  static const jsonconf::Table<PlantParams>& table();
  // Exactly the firmware's model: no friction, equal motors.
  static PlantParams from_robot(const RobotConfig& robot);
  // @throws ConfigError naming the parameter when a value is unusable (non-positive mass,
  // radius, resistance ...). Called by Plant's constructor.
  void validate(const std::string& source = "plant") const;
};

// How the simulated robot differs from the firmware's model: scale factors and additions
// applied to PlantParams::from_robot(). All optional (defaults: no deviation).
struct PlantDeviations {
  double mass_scale = 1;               // [1]
  double inertia_scale = 1;            // [1] on I_c
  double com_offset_delta_m = 0;       // [m] added to d
  double wheel_radius_scale = 1;       // [1] both wheels (odometry then disagrees with truth)
  double half_track_scale = 1;         // [1]
  double rotor_inertia_scale = 1;      // [1]
  double motor_resistance_scale = 1;   // [1]
  double torque_constant_scale = 1;    // [1] on K_T and K_b of both motors
  double left_motor_scale = 1;         // [1] extra on the left motor's K_T and K_b
  double right_motor_scale = 1;        // [1]
  double coulomb_friction_nm = 0;      // [N m] per wheel
  double viscous_friction_nms = 0;     // [N m s/rad] per wheel
  double coulomb_smoothing_radps = 0.05;  // [rad/s]

  static const jsonconf::Table<PlantDeviations>& table();
  PlantParams apply(const RobotConfig& robot) const;
};

struct PlantState {
  double x_m = 0;               // [m] axle midpoint A
  double y_m = 0;               // [m]
  double theta_rad = 0;         // [rad] heading, continuous
  double v_mps = 0;             // [m/s] forward speed of A
  double omega_radps = 0;       // [rad/s] yaw rate
  double wheel_left_rad = 0;    // [rad] wheel angle, forward positive
  double wheel_right_rad = 0;   // [rad]
};

class Plant {
 public:
  // @throws ConfigError from params.validate().
  explicit Plant(const PlantParams& params, const PlantState& initial = {});

  // Advances by dt with the motor voltages held (clipped to +-V_supply).
  // @throws std::invalid_argument for dt <= 0 or a non-finite voltage.
  void step(double dt_s, double left_v, double right_v);

  const PlantState& state() const { return state_; }
  const PlantParams& params() const { return params_; }
  // Replaces the state (energy accumulators keep counting from their values).
  void set_state(const PlantState& s) { state_ = s; }
  double time_s() const { return time_s_; }  // [s] sum of the steps

  double wheel_rate_left_radps() const;   // (v - R omega) / r
  double wheel_rate_right_radps() const;  // (v + R omega) / r
  // C = A + L (cos theta, sin theta).
  Eigen::Vector2d controlled_point(double lookahead_m) const;

  // The last step's voltages after clipping, and whether a command was clipped.
  double applied_left_v() const { return applied_left_v_; }
  double applied_right_v() const { return applied_right_v_; }
  bool saturated() const { return saturated_; }

  // Accelerations at the current state with the last applied voltages.
  double accel_mps2() const;        // vdot
  double yaw_accel_radps2() const;  // omegadot
  // Acceleration of a body point sensor_x_m ahead of A, in the body frame:
  // (vdot - x_s omega^2, v omega + x_s omegadot) [m/s^2] (forward, left).
  Eigen::Vector2d body_accel_mps2(double sensor_x_m = 0) const;
  // Wheel torques of the last applied voltages at the current state [N m].
  double motor_torque_left_nm() const;
  double motor_torque_right_nm() const;

  double kinetic_energy_j() const;     // m_eff v^2 / 2 + I_eff omega^2 / 2
  double motor_work_j() const { return work_j_; }
  double friction_loss_j() const { return friction_j_; }
  double electrical_energy_j() const { return electrical_j_; }

 private:
  using Vec = Eigen::Matrix<double, 10, 1>;
  Vec derivative(const Vec& y, double ul, double ur) const;
  struct Wheel {
    double motor_nm, friction_nm, current_a;
  };
  Wheel wheel(double omega_wheel, double u, double scale) const;

  PlantParams params_;
  PlantState state_;
  double m_eff_, i_eff_;
  double time_s_ = 0;
  double applied_left_v_ = 0, applied_right_v_ = 0;
  bool saturated_ = false;
  double work_j_ = 0, friction_j_ = 0, electrical_j_ = 0;
};

}  // namespace ground
