// `ground identify`: the robot's model from its own runs (README "Bring up a new robot").
//
// Input: run logs (runlog.hpp) of one robot, best of `ground tx --traj ident`. Per telemetry frame
// (PROTOCOL.md 7.x TELEMETRY) it uses the robot time, both encoder counts, the INS yaw and the
// motor commands (volts). Two nonlinear least-squares problems, solved with Ceres Solver:
//
// 1. Kinematics. The INS yaw change from a reference frame against the wheels':
//      psi(k) - psi(k0) = a (phi_R(k) - phi_R(k0)) - b (phi_L(k) - phi_L(k0)),
//    a = r_R / (2 R), b = r_L / (2 R) (phi: wheel angles from the counts). Straight moves give
//    b / a = r_L / r_R (the wheel-radius ratio), turns on the spot give R / r. The absolute
//    length scale (the mean wheel radius r) is not in volts, counts and yaw.
// 1b. The length scale, from a measured distance (IdentifyOptions::measured_distance_m: the
//    straight line on the floor between the axle midpoint's positions at the run's first and
//    last telemetry frame): the odometry of the run for a unit mean radius, D1 = |sum of the
//    wheels' mean travel (with the ratio of 1) turned by the INS heading|, gives r = D / D1
//    (over several runs: least squares, r = sum D D1 / sum D1^2). Without a measurement the
//    input's mean radius is kept and said so. Everything identified relative to r follows it:
//    R = r / (a + b), the effective mass (the wheel angles see m_eff r^2: it is fitted with the
//    scaled radius), the mass. Scale-free: the ratio, the motors' scales, the yaw inertia (the
//    wheel angles see I_eff / (R / r)^2), the friction torques.
//    The INS acceleration (TELEMETRY ins_ax) against the wheels' is also fitted for the scale
//    (Result::accel_radius_m) and reported only: on the emulated ident run it is 5-8 % off with
//    a statistical uncertainty of ~1 %, against the 0.2 % needed, and a real accelerometer's
//    scale-factor error is of the order of a percent (README).
// 2. Dynamics. The reduced model (DESIGN.md section 3) with each motor's constants scaled by
//    its own factor (K_T and K_b together, their ratio kept from the input), the effective mass
//    m_eff = m + 2 N^2 J_m / r^2 and yaw inertia I_eff = I_c + m d^2 + 2 N^2 J_m R^2 / r^2, and
//    per-wheel Coulomb (tanh) and viscous friction, simulated from the logged volts (each frame's
//    command for its first control tick, the mean of it and the next frame's for the second)
//    over each stretch of consecutive frames, from the wheel rates measured at its start; the
//    residuals are the predicted minus the counted wheel-angle increments of every frame.
//    Identifiable from volts and rates: the two motor scales, m_eff, I_eff and the friction;
//    not: R_a and N (only K_T / R_a and N K_b act: R_a is kept), m apart from J_m (J_m is kept),
//    d (its terms m d omega^2 are small: kept).
//
// Each estimate has a standard uncertainty from the Jacobian at the solution (Ceres
// Covariance, scaled by the residuals' variance). A parameter whose relative uncertainty exceeds
// kMaxRelativeSigma, or that lies in a direction the Jacobian barely sees (its column-normalised
// smallest singular value below 5 % of the largest: then all the parameters sharing that
// direction), is reported as not
// identifiable from these logs, held at the input's value, and the fit redone without it: a plain
// circle, for instance, cannot tell the wheel ratio from the track width.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ground/config.hpp"

namespace ground::ident {

// One telemetry frame as identify uses it.
struct Frame {
  double t_s = 0;  // robot time [s]
  std::int32_t enc_left = 0, enc_right = 0;
  double ins_yaw = 0;  // [rad] wrapped
  double ins_ax = 0;   // [m/s^2] body forward acceleration
  double volts_left = 0, volts_right = 0;
  std::uint8_t state = 0;     // rl_robot_state
  std::uint32_t session = 0;  // HELLO_ACKs before it
};

struct RunData {
  std::string name;                       // the log's path
  nlohmann::json header;                  // the log's header
  std::optional<std::uint32_t> robot_id;  // from HELLO_ACK (the last one)
  std::vector<Frame> frames;
};

// Reads the telemetry and the robot id of a run log.
// @throws ConfigError naming the path: not a run log, unreadable, no telemetry, two robot ids.
RunData read_run(const std::string& path);

// The length scale's measurement (header comment, 1b).
struct IdentifyOptions {
  // Per run (empty, or one per run: absent = that run not measured) [m], finite and > 0.
  std::vector<std::optional<double>> measured_distance_m;
  double distance_sigma_m = 0.002;  // the measurement's standard uncertainty [m] (a tape)
};

// The straight-line displacement of a run's axle midpoint from its first telemetry frame to its
// last, dead-reckoned for a unit mean wheel radius: the wheels' mean travel (ratio r_L / r_R =
// `ratio`) turned by the INS heading (unwrapped, averaged over each frame interval) [m per m of
// radius]. @throws ConfigError naming the run when it holds frames of two sessions (the counts
// restart).
double unit_displacement(const RunData& run, double ratio, double encoder_cpr);

// A relative standard uncertainty above this: not identifiable from the logs (two of them would
// exceed the 5 % a model error the law tolerates; a plain circle's effective mass, 2.2 %, is
// then refused, the ident run's worst, the yaw inertia's 0.9 %, kept).
inline constexpr double kMaxRelativeSigma = 0.02;

struct Estimate {
  std::string name;  // "wheel_radius_ratio", "half_track_m", ...
  std::string unit;
  std::string doc;
  double input = 0;  // the input robot.json's value (what is kept when not identifiable)
  double value = 0;  // the estimate (= input when not identified)
  double sigma = 0;  // standard uncertainty (0 when not identified)
  bool identified = false;
  std::string why;  // when not identified: why
};

struct Result {
  std::vector<Estimate> estimates;
  RobotConfig robot;         // the input with the identified values written in
  double yaw_rms_rad = 0;    // kinematic fit residual
  double wheel_rms_rad = 0;  // dynamic fit residual, per frame increment
  std::size_t frames = 0;    // telemetry frames used
  std::size_t yaw_residuals = 0, wheel_residuals = 0;
  std::vector<std::string> kept;    // what is kept from the input and why (one line each)
  std::vector<std::string> unsafe;  // an estimate outside the robot's safe bounds: not written
  std::string scale_source;         // where wheel_radius_m came from (one line)
  // The mean radius from the INS acceleration against the wheels' (reported only): value and
  // standard uncertainty [m], the frames used; absent when the runs hold too little acceleration.
  std::optional<double> accel_radius_m, accel_radius_sigma_m;
  std::size_t accel_frames = 0;
  const Estimate* find(const std::string& name) const;
};

// The estimates from the runs (all of one robot: the caller checks), starting from `input`.
// @throws ConfigError when the runs hold too little to fit anything (< 50 frames of motion), or
// a measured distance is not finite and positive, its run's odometry ends less than
// kMinDisplacementM from its start, or the two disagree by more than a factor 1.25 (naming the
// run and the numbers).
Result identify(const std::vector<RunData>& runs, const RobotConfig& input,
                const IdentifyOptions& opt = {});

// A measured run must end at least this far from its start (odometry, input radius) [m]: the
// tape's 2 mm are then at most 0.4 % of it.
inline constexpr double kMinDisplacementM = 0.5;

}  // namespace ground::ident
