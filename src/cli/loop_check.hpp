// The closed loop in discrete time, as the robot runs it: identified from the emulator itself,
// so that every effect the firmware has is in it (the control period, the estimator's
// dynamics, the controller's own states, the actuation delay, the zero-order hold of the
// volts over a tick). `ground gains` reports it, `ground tx` refuses what fails it (unless
// --force), `ground tune` uses it as a constraint.
//
// Method, per case (a straight line at the cruise speed; the configured circle):
//   1. A nominal scenario from the robot model: plant = model, no noise, no friction, an ideal
//      link, encoders of kEncoderCpr counts/rev (the robot told the same: quantisation would
//      swamp the response), the control period and actuation delay of the options.
//   2. A whole in-process session (emu/inprocess.hpp) tracks the case's trajectory; after
//      settle_s of trajectory time, at a control tick, a pulse of pulse_v volts is added at one
//      wheel's plant input for one control period (EmuRobot::set_input_disturbance); a second
//      run with the same seed and no pulse is the nominal. Deterministic: both runs are
//      identical up to the pulse. A pulse that saturates a wheel where the nominal does not is
//      halved (up to kPulseHalvings times: a longer period holds it longer).
//   3. At every control tick after it, y = (C's position along and across the nominal heading,
//      heading, v, omega, the two commanded volts) of the pulsed run minus the nominal: the
//      impulse response of the loop linearised about the trajectory, sampled at the control
//      ticks (on the circle too: the errors in the robot frame make it time-invariant). One
//      pulsed run per wheel: Markov parameters Y_k (7 x 2), each output scaled by its RMS.
//   4. The Eigen Realisation Algorithm (ground/era.hpp) gives A; its eigenvalues are the
//      loop's discrete-time poles: |lambda| < 1 stable, 1 - max |lambda| the margin. Each
//      mode's energy share: the energy of its own term C v_i lambda_i^(k-1) w_i^T B of the
//      Markov parameters over the response's (A = V diag(lambda) V^-1).
//   5. ERA fits spurious poles >= 1 with almost no share beside a slow mode (H2 on the line at
//      50 Hz or with a tick of delay: 1.018 with 2e-7 of the response, while the loop runs
//      stably). So a fitted pole >= 1 in a linear loop is put to the test: the three runs again
//      over kConfirmFactor x the window; the response's RMS over its last tenth (at least 10
//      ticks) against its RMS over the same length at the end of the first window. If it grew
//      (>= 1) the pole is confirmed, else refuted (LoopCase::refuted_modes, not judged).
// A case fails, with a named reason: "faulted" (the session was not running the trajectory
// through the window), "diverged" (the nominal's true error above diverged_m, or not finite),
// "saturated" (a wheel saturated on some tick of the window in any run: the loop there is not
// the linear one identified), "unstable" (a fitted pole >= 1 that the longer runs confirm, or
// any in a loop that saturated), "nearly unstable" (>= threshold, among the poles the response
// resolves, LoopCase::slow_modes, and carries, LoopCase::weak_modes: share < kMinEnergyShare).
#pragma once

#include <complex>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ground/config.hpp"
#include "ground/era.hpp"
#include "options.hpp"

namespace ground::cli {

struct LoopCheckOptions {
  std::optional<double> control_period_ms;  // [ms] absent: the robot's control_period_ms
  double actuation_delay_ms = 0;            // [ms] command -> plant latency (a robot.json has
                                            // none: 0, as the emulator's nominal scenario)
  // [1] max |lambda| at or above: "nearly unstable". Not the 0.98: Kanayama+PI's
  // default gains put its critically damped lateral pair at exp(-T v_r sqrt(ky)) = 0.980 by
  // design (measured 0.982 at 100 Hz, a 0.5 s mode, no saturation, 0.16 mm): README.
  double threshold = 0.99;
  double pulse_v = 3.0;      // [V] pulse height (one control period, one wheel)
  double settle_s = 3.0;     // [s] trajectory time of the pulse
  double horizon_s = 1.5;    // [s] impulse response length (at least kMinTicks ticks)
  double diverged_m = 0.05;  // [m] nominal true error above this: "diverged"
  unsigned jobs = 1;         // the six runs over this many threads (the result is the same)
  static constexpr std::uint32_t kEncoderCpr = 10000000;  // [counts/rev]
  static constexpr int kMinTicks = 40;
  // A mode whose own term carries less of the response's energy than this is not judged.
  static constexpr double kMinEnergyShare = 1e-4;
  static constexpr int kPulseHalvings = 3;  // a saturating pulse: halved up to this often
  static constexpr int kConfirmFactor = 4;  // a fitted pole >= 1: runs this many windows long
  // @throws ConfigError naming the option for a non-finite or out-of-range value: period in
  // [5, 50] ms and a whole number of ms (the robot's range, SET_PARAMS), delay in [0, 1000] ms,
  // threshold in (0, 2], pulse in (0, 6] V, settle_s in [1, 60] s, horizon_s in (0, 30] s.
  void validate() const;
};

struct LoopCase {
  std::string name;                               // "line", "circle"
  std::string what;                               // the trajectory ("line at 0.2 m/s", ...)
  std::vector<std::complex<double>> eigenvalues;  // of the identified A, descending |lambda|
  std::vector<double> energy_shares;              // of each eigenvalue's mode (header comment)
  // max |lambda| of the modes the check keeps: those the response carries, a pole >= 1 only
  // when the longer runs confirm it (fitted_radius: of every fitted mode).
  double spectral_radius = 0;
  double fitted_radius = 0;
  double margin = 0;   // 1 - spectral_radius
  int order = 0;       // ERA model order
  double pulse_v = 0;  // [V] the pulse used (LoopCheckOptions::pulse_v, or halved)
  // Stable poles with |lambda|^ticks > 1/2: the response does not resolve them (a drift fits
  // as well); judged only at >= 1 ("unstable"), not against the threshold.
  std::vector<double> slow_modes;
  // |lambda| of the modes carrying < kMinEnergyShare of the response: not judged.
  std::vector<double> weak_modes;
  // Fitted poles >= 1 that the longer runs refute (their response decays); empty when none
  // was fitted or it was confirmed.
  std::vector<double> refuted_modes;
  int confirm_ticks = 0;      // length of the confirming runs; 0: none was run
  double confirm_growth = 0;  // their response's RMS over the last tenth / over the window's
  double fit_residual = 0;    // relative RMS of the Markov parameters the model misses
  int ticks = 0;              // control ticks of the impulse response
  int saturated_ticks = 0;    // of the window, over the three runs
  double nominal_err_m = 0;   // [m] max true error of the nominal over the window
  std::vector<std::string> failures;  // named reasons (header comment); empty: pass
  bool ok() const { return failures.empty(); }
};

struct LoopCheck {
  Controller controller = Controller::kH2;
  double control_period_ms = 0;   // [ms] used
  double actuation_delay_ms = 0;  // [ms] used
  double threshold = 0.99;
  double pulse_v = 3.0;         // [V] asked (a case may have halved it)
  std::vector<LoopCase> cases;  // line, circle
  double wall_s = 0;            // [s] wall time of the check
  bool ok() const;
  // "" when ok, else "line: nearly unstable (max |lambda| 0.9951 >= 0.99); circle: ...".
  std::string reason() const;
};

// Identifies and checks the loop (header comment). `gains.controller` is ignored: `c` is run.
// @throws ConfigError for invalid options or gains the controller cannot run (h2i without its
// block), naming them.
LoopCheck check_loop(const RobotConfig& robot, const GainsConfig& gains, Controller c,
                     const LoopCheckOptions& opt);

// The options from --control-period-ms, --actuation-delay-ms|-ticks (options.hpp): absent,
// the period of `robot` (as the robot is told it) and `delay_ms` (0, or an emulated
// scenario's); ticks are of the period used.
LoopCheckOptions loop_check_options(const LoopArgs& a, const RobotConfig& robot,
                                    double delay_ms = 0);

// The report, as `ground gains` prints it (lines without a trailing newline) and as JSON.
std::vector<std::string> loop_check_text(const LoopCheck& r);
nlohmann::json loop_check_json(const LoopCheck& r);

}  // namespace ground::cli
