// `ground tune`: a controller's gains searched on the emulator (README "ground tune").
//
// Search space (tune_space): the controller's gains on a log-scaled box, x_i = ln(value_i):
//   h2:          alpha2, g211, G222(1,1), G222(2,2)   (G222's off-diagonal and G212 from the start)
//   h2i:         those and the integral gain ki       (fmax from the start)
//   kanayama_pi: kx, ky, ktheta, kp, ki
// G212 does not enter the law (it sends eta = alpha2 g211 and Phi = alpha2 G222 only): it changes
// which weights pass the paper's conditions, not how the robot moves, so searching it would spend
// evaluations on a flat direction. It is kept, and the conditions are checked with it.
//
// One evaluation of a point: its gains are checked first (design_gains: G222, G2 and X2
// symmetric positive definite; the robot's safe bounds, to_wire): a point that fails is
// infeasible and not simulated. Otherwise every trajectory runs on every draw of the scenario
// (bench_run: a whole emulated session in virtual time, the true error after settling), in
// parallel over `jobs` threads, each run a function of (gains, draw, trajectory) alone. Per
// trajectory the objective is the mean over the draws of the run's RMS (rms), the 95th
// percentile over the draws of the RMS (p95), or the mean of the paper's cost J (J, measured
// with the START's weights at every point: with each point's own, shrinking the weights would
// shrink J whatever the robot does); the figure
// of the point is the MEAN over the trajectories. Constraints: no run failed (bench_run's
// failure: faulted, diverged, saturated over 20 %) and every run saturated at most
// saturation_max_pct of its ticks; a point violating one is infeasible.
//
// When TuneOptions::loop_check is set (`ground tune` sets it unless --no-loop-check), a point
// that passes the conditions must also pass the discrete-time loop check (loop_check.hpp: the
// closed loop identified on the nominal emulator at the robot's control period, every pole
// below the check's threshold, 0.99, no saturation in its window: "passes with margin"); a
// point that fails it is infeasible, its reason the check's reason(). It is still simulated:
// the optimiser is given its figure x (1 + 100 v), v the violation (max |lambda| - threshold,
// or 0.01 for a saturated, diverged or faulted case), an exterior penalty continuous at the
// boundary, since a step of 1e6 there wrecks BOBYQA's quadratic model (README "ground tune").
//
// The other infeasible points get a penalty above any feasible figure, graded so that the
// optimiser is told which way is better: 3e6 (conditions), 2e6 + 1e6 x the fraction of failed
// runs, 1e6 + 1e4 x the worst saturation [%]. The feasible figures are far below 1e6 (metres,
// or J). The best point is the lowest figure among the FEASIBLE points (the start when none is).
//
// The optimiser is NLopt's BOBYQA or Sbplx (derivative-free, local, sequential) from the start
// point, at most `budget` objective calls. Results depend on (robot, start gains, draws, trajs,
// settings, objective, algorithm, budget, seed) alone, never on jobs: the runs of a point are
// combined in a fixed order, and NLopt's own generator is seeded with `seed`.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "bench_run.hpp"
#include "ground/config.hpp"
#include "ground/emu/scenario.hpp"
#include "loop_check.hpp"

namespace ground::cli {

enum class TuneObjective { kRms, kP95, kJ };
const char* objective_name(TuneObjective o);  // "rms", "p95", "J"

struct TuneParam {
  std::string name;       // "alpha2", "G222_11", "kx", ...
  std::string unit;       // "sqrt(s/kg)", "1/s", ...
  double lo = 0, hi = 0;  // the box, in the parameter's unit (searched as ln)
};

// The box of a controller (header comment). Ranges hold the defaults (config/gains.json) and the
// paper-style soft weights well inside.
std::vector<TuneParam> tune_space(Controller c);

struct TuneEval {
  std::uint64_t index = 0;     // 0: the start gains; then in the order evaluated
  std::vector<double> values;  // the parameters, in tune_space order and units
  double figure = 0;           // what is minimised: the objective, or the penalty
  bool feasible = false;
  std::string reason;                // why infeasible ("" when feasible)
  bool simulated = false;            // the runs were made (the conditions passed)
  std::vector<double> traj_figures;  // per trajectory (simulated only)
  std::vector<double> traj_rms_m;    // per trajectory: mean RMS over the draws [m]
  double saturated_max_pct = 0;      // [%] worst run
  bool loop_checked = false;         // the loop check ran on it (the conditions passed)
  double loop_radius = 0;            // [1] its max |lambda| over the cases (loop_checked only)
};

struct TuneOptions {
  Controller controller = Controller::kH2;
  TuneObjective objective = TuneObjective::kRms;
  std::string algorithm = "bobyqa";  // "bobyqa" | "sbplx"
  std::uint64_t budget = 60;         // NLopt objective calls
  unsigned jobs = 1;
  std::uint64_t seed = 1;            // NLopt's generator
  std::vector<emu::Scenario> draws;  // the scenario's draws (one for a concrete scenario)
  std::vector<std::string> trajs{"circle", "square"};
  BenchSettings settings;
  double saturation_max_pct = 5.0;  // [%] of control ticks, every run
  // The discrete-time loop check as a constraint (header comment); absent: not checked.
  std::optional<LoopCheckOptions> loop_check;
  // After each new evaluation (not the start's), with the best so far and the seconds elapsed.
  std::function<void(const TuneEval& e, const TuneEval& best, double elapsed_s)> on_eval;
};

struct TuneResult {
  std::vector<TuneParam> params;
  TuneEval start;               // the start gains as given
  TuneEval best;                // the best evaluation (the start when nothing beat it)
  GainsConfig best_gains;       // the start's file with the best point's gains
  std::vector<TuneEval> trace;  // every evaluation, the start's first
  std::uint64_t calls = 0;      // NLopt objective calls (repeated points answered from a cache)
  std::string stop;             // why NLopt stopped ("budget reached", "converged (xtol)", ...)
  double wall_s = 0;            // [s] not part of the result proper: differs with jobs
  double loop_check_s = 0;      // [s] of wall_s spent in the loop check
  std::uint64_t loop_checks = 0, loop_failures = 0;  // points checked, of them failed
};

// The gains of `start` with the point's values (tune_space order) in place.
GainsConfig with_values(const GainsConfig& start, Controller c, const std::vector<double>& v);

// Runs the search. @throws ConfigError when the start gains lack what the controller needs
// (h2i: its block) or the options are invalid (budget 0, no draws).
TuneResult tune(const RobotConfig& robot, const GainsConfig& start, const TuneOptions& o);

}  // namespace ground::cli
