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
// kg m^2 here, so 1 ms has a wide margin with the defaults). There is no true stiction in this
// rigid model (see "Effects" below for the stick-slip one).
//
// Energy: KE = m_eff v^2 / 2 + I_eff omega^2 / 2 satisfies d KE/dt = sum(tau omega_wheel)
// exactly (the Coriolis matrix is skew), so over any run
//   KE(t) - KE(0) = motor_work - friction_loss,
// with motor_work = integral sum(tau_motor omega_wheel) dt and friction_loss = integral
// sum(tau_friction omega_wheel) dt >= 0, both integrated by the same RK4 step as the state
// (electrical energy integral sum(u i), i = (u - N K_b omega_wheel) / R_a, too).
// Inputs are held constant over a step (zero-order hold).
//
// ---- Effects (PlantParams fields, each off by default) ----
// With every effect off the plant runs the rigid model above, with the same arithmetic in the
// same order as before the effects existed (the golden runs depend on it). Effects that act on
// the input alone keep the rigid model; the others switch to the reduced or the hybrid model.
//   Driver (motor_driver.hpp; any model): pwm_bits quantises the duty, driver_deadband_v zeroes
//     small commands, battery_resistance_ohm sags the bus voltage under load (it depends on the
//     motor speeds, so it is evaluated inside the derivative: reduced or hybrid model).
//   Reduced model (PlantModelKind::kReduced) for left/right_wheel_radius_scale != 1,
//     wheel_inertia_kgm2 > 0 or battery_resistance_ohm > 0: the no-slip dynamics derived below
//     for unequal wheels, as cheap as the rigid model.
//   Hybrid model (PlantModelKind::kHybrid) for backlash_deg > 0, stiction_torque_nm > 0,
//     longitudinal_friction_coefficient or lateral_friction_coefficient (and then every other
//     effect too): the degrees of freedom and constraints described below.
// The actuation delay is not here: it is a property of the robot's computer and driver timing,
// applied by the emulator between the firmware's hal_set_motor_volts and this plant
// (emu/robot.hpp), so that the plant's input stays "the volts at the driver now".
//
// ---- Unequal wheels: the reduced dynamics again ----
// Wheel radii r_L = r s_L, r_R = r s_R, true half track R. Rolling without slip, the contact
// points move with A's speed minus/plus R omega:
//   r_R omega_R = v + R omega,  r_L omega_L = v - R omega
//   => v = (r_R omega_R + r_L omega_L) / 2,  omega = (r_R omega_R - r_L omega_L) / (2 R).
// With J = N^2 J_m + J_w the inertia turning with each wheel (rotor through the gears plus the
// wheel's own), the kinetic energy is
//   T = m (v^2 + d^2 omega^2) / 2 + I_c omega^2 / 2 + J (omega_R^2 + omega_L^2) / 2
//     = nu^T Mbar nu / 2,   Mbar = diag(m, I_c + m d^2) + J (b_R b_R^T + b_L b_L^T),
//   b_R = (1, R) / r_R,  b_L = (1, -R) / r_L   (omega_R = b_R . nu, omega_L = b_L . nu):
//   Mbar_11 = m + J (1/r_R^2 + 1/r_L^2)          (each wheel reflects J / r_i^2 to the mass)
//   Mbar_22 = I_c + m d^2 + J R^2 (1/r_R^2 + 1/r_L^2)   (and J R^2 / r_i^2 to the inertia)
//   Mbar_12 = J R (1/r_R^2 - 1/r_L^2)            (a coupling that vanishes for equal wheels).
// The virtual power of the wheel torques is tau_R omega_R + tau_L omega_L = nu^T Bbar tau:
//   Bbar = [b_R b_L] = [[1/r_R, 1/r_L], [R/r_R, -R/r_L]]   (tau = (tau_R, tau_L)).
// Mbar is constant, so the only velocity terms are the body's: Vbar(omega) nu as in section 3:
//   Mbar nudot + Vbar(omega) nu = Bbar tau,   Vbar = [[0, -m d omega], [m d omega, 0]].
// With s_L = s_R this is the rigid model above (Mbar_12 = 0, Mbar = diag(m_eff, I_eff)). A
// smaller left wheel at equal wheel rates turns the robot left on an arc of radius
//   rho = v / omega = R (r_R + r_L) / (r_R - r_L)   (3 % small: rho = 65.7 R).
//
// ---- The hybrid model ----
// Generalised velocities u = (v, v_y, omega, omega_wL, omega_wR, omega_mL, omega_mR): A's speed
// along and across the heading, the yaw rate, each wheel's spin and each motor's speed (the
// motor side of the gearbox, in wheel units: motor angle / N). Kinetic energy u^T M u / 2 with
// the body block [[m, 0, 0], [0, m, m d], [0, m d, I_c + m d^2]] (the centre of mass moves with
// (v, v_y + d omega)), J_w on each wheel and J_r = N^2 J_m on each motor side. In the rotating
// body frame (quasi-velocities) the body equations are
//   m (vdot - omega (v_y + d omega))          = F_x = F_L + F_R
//   m (v_ydot + d omegadot + omega v)         = F_y
//   (I_c + m d^2) omegadot + m d v_ydot + m d v omega = M_z = R (F_R - F_L)
// (the velocity terms do no work: u . f_coriolis = 0). Each wheel: J_w omegadot_w = tau_g -
// r_i F_i; each motor side: J_r omegadot_m = tau_motor(omega_m) - tau_friction(omega_m) -
// tau_g, with tau_g the torque the gears pass to the wheel. Friction acts on the motor side
// (the gear train, before the play); the wheel side has none of its own, so gears that carry
// almost no load (a steady straight run) float in the play and touch now on one flank, now on
// the other, as an unloaded gear train does. Constraints, each a row g with g . u = 0 and a
// force g^T lambda on the equations:
//   gear L/R      omega_w - omega_m = 0; lambda = tau_g. Without backlash always held. With
//                 backlash the gap delta = phi_m - phi_w lies in [-b/2, b/2]; the gears are
//                 engaged at delta = s b/2 while s tau_g >= 0, free inside the gap.
//   stick L/R     omega_m = 0 (stiction only); lambda the static friction, held while
//                 |lambda| <= tau_s; sliding, the friction is tau_c sign(omega_m) + b omega_m
//                 exactly (no tanh).
//   ground L/R    r_i omega_w - (v -/+ R omega) = 0 (longitudinal_friction_coefficient only);
//                 lambda = -F_i, held while |lambda| <= mu_x N_i; slipping, |F_i| = mu_x N_i
//                 against the contact point's slip velocity.
//   lateral       v_y = 0 (lateral_friction_coefficient only); lambda = F_y, held while
//                 |lambda| <= mu_y (N_L + N_R); sliding, |F_y| = mu_y (N_L + N_R) against v_y.
// While every constraint holds (and without stiction, whose sliding friction is exact rather
// than tanh-smoothed) the model is exactly the reduced one above.
// Normal loads are static: N_L = N_R = m g (c - d) / (2 c) with the caster c ahead of A
// (caster_offset_m; absent: the wheels carry m g). The friction limits are a box (longitudinal
// and lateral independent), not a circle.
// For a set of held constraints G (rows g), u = S z with S a basis of null(G); with
// P = S (S^T M S)^-1 S^T the accelerations are udot = P f and the constraint forces
// lambda = (G G^T)^-1 G (M P - I) f, both linear in the free forces f: P and that map are
// computed once per set of held constraints (a "mode") and cached, so a step costs about 1.3
// times the rigid one on a steady run, 2 times with a reversal every 50 ms (bench_plant). A step:
//   1. at its start, release every held constraint whose force is over its limit (gears that
//      would pull, static friction over tau_s, grip over mu N), the worst first;
//   2. RK4 over the step in that mode (inputs held);
//   3. events: a gap that closed or a sliding velocity that crossed zero. The step is redone to
//      the first event (located by linear interpolation, at most 4 per step), the constraint
//      engaged there by an inelastic impulse, u+ = P M u (M-orthogonal projection: momentum kept
//      in every free direction, the kinetic energy lost counted in impact_loss_j). A static
//      friction that would have to deliver more impulse than its limit times the step lets go.
// No stiff element is added: the contact forces are exact constraints or constant Coulomb
// forces, so the 1 ms step stays stable. The one new bound is the motor side alone in the
// play with the tanh friction: dt < 2.78 J_r / (tau_c / w_s + b + N^2 K_T K_b / R_a)
// (max_stable_step_s() reports the smaller of it and the rigid bound).
// Energy: d(u^T M u / 2)/dt = motor work - friction - slip losses exactly (the constraint forces
// do no work), so KE(t) - KE(0) = motor_work - friction_loss - slip_loss - impact_loss, and
// battery_energy = electrical_energy + battery_loss.
#pragma once

#include <Eigen/Core>

#include <memory>
#include <optional>

#include "ground/config.hpp"
#include "ground/jsonconf.hpp"
#include "ground/motor_driver.hpp"

namespace ground {

namespace detail {
class PlantModel;
}

// Which model a Plant runs (header comment, "Effects").
enum class PlantModelKind {
  kRigid,    // the model above, exactly
  kReduced,  // the same no-slip dynamics with unequal wheels, wheel inertia, battery sag
  kHybrid,   // extra degrees of freedom and constraints: backlash, stick-slip, tyre slip
};

// Physical parameters of the simulated robot. May differ from the firmware's RobotConfig.
struct PlantParams {
  double mass_kg = 0;                     // [kg] m (body)
  double inertia_kgm2 = 0;                // [kg m^2] I_c about the centre of mass
  double com_offset_m = 0;                // [m] d, centre of mass ahead of A
  double wheel_radius_m = 0;              // [m] r
  double half_track_m = 0;                // [m] R
  double rotor_inertia_kgm2 = 0;          // [kg m^2] J_m per motor
  double gear_ratio = 1;                  // [1] N
  double motor_resistance_ohm = 0;        // [ohm] R_a
  double torque_constant_nm_a = 0;        // [N m/A] K_T
  double backemf_constant_vs_rad = 0;     // [V s/rad] K_b
  double supply_voltage_v = 0;            // [V] |u| <= V
  double left_motor_scale = 1;            // [1] scales K_T and K_b of the left motor
  double right_motor_scale = 1;           // [1] scales K_T and K_b of the right motor
  double coulomb_friction_nm = 0;         // [N m] tau_c per wheel, at the wheel
  double viscous_friction_nms = 0;        // [N m s/rad] b per wheel
  double coulomb_smoothing_radps = 0.05;  // [rad/s] w_s of the tanh
  // Effects beyond the rigid model (header comment, "Effects"); the defaults turn them off.
  double left_wheel_radius_scale = 1;   // [1] r_L = r * this
  double right_wheel_radius_scale = 1;  // [1] r_R = r * this
  double wheel_inertia_kgm2 = 0;        // [kg m^2] J_w, each wheel's own spin inertia
  double backlash_deg = 0;              // [deg] b, total play between each motor and its wheel
  double stiction_torque_nm = 0;        // [N m] tau_s per wheel (>= tau_c); > 0: stick-slip
  std::optional<double> longitudinal_friction_coefficient;  // [1] mu_x: grip limit mu_x N_i
  std::optional<double> lateral_friction_coefficient;       // [1] mu_y: limit mu_y (N_L + N_R)
  std::optional<double> caster_offset_m;  // [m] c, caster ahead of A (absent: wheels carry all)
  double driver_deadband_v = 0;           // [V] commands below it give no output
  std::optional<int> pwm_bits;            // [bits] duty resolution per polarity
  double battery_resistance_ohm = 0;      // [ohm] R_b: supply sag R_b x battery current

  double effective_mass_kg() const;       // m + 2 N^2 J_m / r^2
  double effective_inertia_kgm2() const;  // I_c + m d^2 + 2 N^2 J_m R^2 / r^2
  double wheel_radius_left_m() const { return wheel_radius_m * left_wheel_radius_scale; }
  double wheel_radius_right_m() const { return wheel_radius_m * right_wheel_radius_scale; }
  // Static normal load on each wheel [N]: m g (c - d) / (2 c), or m g / 2 without a caster.
  double wheel_load_n() const;
  // The driver stage (supply, PWM, deadband, battery).
  MotorDriver driver() const;
  // The model these parameters need (header comment, "Effects").
  PlantModelKind model_kind() const;

  // The declared fields (flat JSON object, keys as the member names; friction, scales,
  // smoothing and every effect optional with the defaults above). Cross-field rules:
  // stiction_torque_nm >= coulomb_friction_nm; backlash needs rotor inertia; slip needs
  // inertia on each wheel (N^2 J_m + J_w > 0, and J_w > 0 with backlash); the centre of mass
  // between the axle and the caster; driver_deadband_v below the supply.
  static const jsonconf::Table<PlantParams>& table();
  // Exactly the firmware's model: no friction, equal motors.
  static PlantParams from_robot(const RobotConfig& robot);
  // @throws ConfigError naming the parameter when a value is unusable (non-positive mass,
  // radius, resistance ...). Called by Plant's constructor.
  void validate(const std::string& source = "plant") const;
  // The effects' cross-field rules (run by the table; fails naming the field).
  void check_effects(const jsonconf::Where& w) const;
};

// How the simulated robot differs from the firmware's model: scale factors and additions
// applied to PlantParams::from_robot(). All optional (defaults: no deviation).
struct PlantDeviations {
  double mass_scale = 1;                  // [1]
  double inertia_scale = 1;               // [1] on I_c
  double com_offset_delta_m = 0;          // [m] added to d
  double wheel_radius_scale = 1;          // [1] both wheels (odometry then disagrees with truth)
  double half_track_scale = 1;            // [1]
  double rotor_inertia_scale = 1;         // [1]
  double motor_resistance_scale = 1;      // [1]
  double torque_constant_scale = 1;       // [1] on K_T and K_b of both motors
  double left_motor_scale = 1;            // [1] extra on the left motor's K_T and K_b
  double right_motor_scale = 1;           // [1]
  double coulomb_friction_nm = 0;         // [N m] per wheel
  double viscous_friction_nms = 0;        // [N m s/rad] per wheel
  double coulomb_smoothing_radps = 0.05;  // [rad/s]
  // Effects: absent = off (and left out of to_json(), so run-log headers of scenarios that do
  // not use them stay as they were). Same names and meaning as in PlantParams.
  std::optional<double> left_wheel_radius_scale;            // [1] on top of wheel_radius_scale
  std::optional<double> right_wheel_radius_scale;           // [1]
  std::optional<double> wheel_inertia_kgm2;                 // [kg m^2]
  std::optional<double> backlash_deg;                       // [deg]
  std::optional<double> stiction_torque_nm;                 // [N m]
  std::optional<double> longitudinal_friction_coefficient;  // [1]
  std::optional<double> lateral_friction_coefficient;       // [1]
  std::optional<double> caster_offset_m;                    // [m]
  std::optional<double> driver_deadband_v;                  // [V]
  std::optional<int> pwm_bits;                              // [bits]
  std::optional<double> battery_resistance_ohm;             // [ohm]

  static const jsonconf::Table<PlantDeviations>& table();
  PlantParams apply(const RobotConfig& robot) const;
};

struct PlantState {
  double x_m = 0;              // [m] axle midpoint A
  double y_m = 0;              // [m]
  double theta_rad = 0;        // [rad] heading, continuous
  double v_mps = 0;            // [m/s] forward speed of A
  double omega_radps = 0;      // [rad/s] yaw rate
  double wheel_left_rad = 0;   // [rad] wheel angle, forward positive
  double wheel_right_rad = 0;  // [rad]
  // Hybrid model only (0 in the rigid one):
  double lateral_mps = 0;         // [m/s] v_y, A's speed to the left of its heading (sliding)
  double backlash_left_rad = 0;   // [rad] delta = motor-side angle - wheel angle, |delta| <= b/2
  double backlash_right_rad = 0;  // [rad]
};

// Which constraints hold (hybrid model; the rigid model: all of them).
struct PlantContacts {
  bool gear_engaged[2] = {true, true};      // left, right: the gears touch (not inside the play)
  bool motor_stuck[2] = {false, false};     // static friction holds the motor side
  bool wheel_slipping[2] = {false, false};  // longitudinal slip
  bool sliding_sideways = false;            // lateral slip of the axle
};

class Plant {
 public:
  // @throws ConfigError from params.validate().
  explicit Plant(const PlantParams& params, const PlantState& initial = {});
  Plant(const Plant& other);
  Plant& operator=(const Plant& other);
  Plant(Plant&&) noexcept;
  Plant& operator=(Plant&&) noexcept;
  ~Plant();

  // Advances by dt with the motor voltages held (clipped to +-V_supply).
  // @throws std::invalid_argument for dt <= 0 or a non-finite voltage.
  void step(double dt_s, double left_v, double right_v);

  const PlantState& state() const { return state_; }
  const PlantParams& params() const { return params_; }
  // Replaces the state (energy accumulators keep counting from their values). Hybrid model:
  // the wheels roll and the motor sides turn with them, at the state's backlash gaps.
  void set_state(const PlantState& s);
  double time_s() const { return time_s_; }  // [s] sum of the steps

  double wheel_rate_left_radps() const;   // (v - R omega) / r; hybrid: the wheel's own spin
  double wheel_rate_right_radps() const;  // (v + R omega) / r
  double motor_rate_left_radps() const;   // motor-side speed in wheel units (= wheel rate
  double motor_rate_right_radps() const;  // when the gears are engaged)
  // The angle the encoder (on the motor shaft) sees, in wheel units: the wheel angle plus the
  // backlash gap delta (the wheel angle itself in the rigid model).
  double encoder_angle_left_rad() const;
  double encoder_angle_right_rad() const;
  PlantModelKind model_kind() const { return kind_; }
  PlantContacts contacts() const;
  // [s] the largest step at which RK4 stays stable in every mode (header comment).
  double max_stable_step_s() const;
  // C = A + L (cos theta, sin theta).
  Eigen::Vector2d controlled_point(double lookahead_m) const;

  // The last step's voltages after the driver (clipping, PWM, deadband; with battery sag the
  // terminal volts at the end of the step), and whether a command was clipped.
  double applied_left_v() const;
  double applied_right_v() const;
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

  double kinetic_energy_j() const;     // m_eff v^2 / 2 + I_eff omega^2 / 2 (hybrid: u^T M u / 2)
  double motor_work_j() const;         // integral sum(tau_motor omega_motor) dt
  double friction_loss_j() const;      // gear-train friction (Coulomb, viscous, stick-slip)
  double electrical_energy_j() const;  // integral sum(u i) dt at the motor terminals
  double slip_loss_j() const;          // tyre sliding (hybrid; 0 otherwise)
  double impact_loss_j() const;        // inelastic engagements: gears closing, sticking
  double battery_energy_j() const;     // integral V I_b dt (= electrical without R_b)
  double battery_loss_j() const;       // integral R_b I_b^2 dt
  double bus_voltage_v() const;        // [V] V_bus at the current state and held duties

 private:
  using Vec = Eigen::Matrix<double, 10, 1>;
  Vec derivative(const Vec& y, double ul, double ur) const;
  struct Wheel {
    double motor_nm, friction_nm, current_a;
  };
  Wheel wheel(double omega_wheel, double u, double scale) const;

  PlantParams params_;
  MotorDriver driver_;
  PlantState state_;
  PlantModelKind kind_ = PlantModelKind::kRigid;
  std::unique_ptr<detail::PlantModel> model_;  // reduced or hybrid; null: the rigid model
  double m_eff_, i_eff_;
  double time_s_ = 0;
  double applied_left_v_ = 0, applied_right_v_ = 0;
  bool saturated_ = false;
  double work_j_ = 0, friction_j_ = 0, electrical_j_ = 0;
};

}  // namespace ground
