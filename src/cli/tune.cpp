#include "tune.hpp"

#include <fmt/format.h>
#include <nlopt.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <map>
#include <mutex>
#include <thread>

#include "ground/error.hpp"
#include "ground/gains.hpp"
#include "ground/stats.hpp"

namespace ground::cli {
namespace {

constexpr double kPenaltyConditions = 3e6;
// A point failing the loop check: its figure x (1 + this x the violation).
constexpr double kLoopPenaltyPerViolation = 100.0;
constexpr double kPenaltyFailed = 2e6;
constexpr double kPenaltySaturated = 1e6;

bool tunes_h2(Controller c) {
  return c == Controller::kH2 || c == Controller::kH2i;
}

// The start's H2 weights (the derived form becomes weights with g211 = eta / alpha2, G222 = Phi /
// alpha2, G212 = 0: the same law).
H2Weights weights_of(const GainsConfig& g) {
  if (g.h2_weights) return *g.h2_weights;
  H2Weights w;
  w.alpha2 = g.h2.alpha2;
  w.g211 = g.h2.eta / g.h2.alpha2;
  w.G222 = g.h2.Phi / g.h2.alpha2;
  return w;
}

std::vector<double> values_of(const GainsConfig& g, Controller c) {
  if (tunes_h2(c)) {
    const H2Weights w = weights_of(g);
    std::vector<double> v{w.alpha2, w.g211, w.G222(0, 0), w.G222(1, 1)};
    if (c == Controller::kH2i) v.push_back(g.h2i->ki);
    return v;
  }
  return {g.kanayama.kx, g.kanayama.ky, g.kanayama.ktheta, g.pi.kp, g.pi.ki};
}

// The best so far: a feasible point beats an infeasible one whatever the figures (a loop-check
// failure's penalised figure may be below a feasible one's); then the lower figure.
bool better(const TuneEval& a, const TuneEval& b) {
  if (a.feasible != b.feasible) return a.feasible;
  return a.figure < b.figure;
}

std::string stop_text(nlopt::result r) {
  switch (r) {
    case nlopt::MAXEVAL_REACHED:
      return "budget reached";
    case nlopt::XTOL_REACHED:
      return "converged (step below 1e-3 in ln of every gain)";
    case nlopt::FTOL_REACHED:
      return "converged (objective change below 1e-4 relative)";
    case nlopt::SUCCESS:
      return "converged";
    case nlopt::STOPVAL_REACHED:
      return "stop value reached";
    case nlopt::MAXTIME_REACHED:
      return "time limit reached";
    default:
      return fmt::format("NLopt result {}", static_cast<int>(r));
  }
}

class Evaluator {
 public:
  Evaluator(const RobotConfig& robot, const GainsConfig& start, const TuneOptions& o)
      : robot_(robot), start_(start), o_(o) {}

  double loop_s() const { return loop_s_; }
  std::uint64_t loop_checks() const { return loop_checks_; }
  std::uint64_t loop_failures() const { return loop_failures_; }

  // Not thread-safe (the loop-check counters): one point at a time.
  TuneEval evaluate(const std::vector<double>& values) {
    TuneEval e;
    e.values = values;
    const GainsConfig g = with_values(start_, o_.controller, values);
    if (std::string why = condition_failure(g); !why.empty()) {
      e.figure = kPenaltyConditions;
      e.reason = std::move(why);
      return e;
    }
    // The loop check's violation (0: passes): how far the slowest pole is past the threshold,
    // 0.01 for a failure that is not a pole's (saturated, diverged, faulted).
    double loop_violation = 0;
    std::string loop_reason;
    if (o_.loop_check) {
      LoopCheckOptions lo = *o_.loop_check;
      lo.jobs = o_.jobs;
      const LoopCheck lc = check_loop(robot_, g, o_.controller, lo);
      e.loop_checked = true;
      for (const LoopCase& c : lc.cases) e.loop_radius = std::max(e.loop_radius, c.spectral_radius);
      loop_s_ += lc.wall_s;
      ++loop_checks_;
      if (!lc.ok()) {
        ++loop_failures_;
        loop_violation = std::isfinite(e.loop_radius)
                             ? std::max(std::min(e.loop_radius, 2.0) - lc.threshold, 0.0)
                             : 1.0;
        if (loop_violation == 0) loop_violation = 0.01;
        loop_reason = "discrete-time loop check: " + lc.reason();
      }
    }
    const std::vector<BenchRun> runs = run_all(g);
    e.simulated = true;
    const std::size_t nd = o_.draws.size();
    std::size_t failed = 0;
    std::string first_failure;
    for (std::size_t t = 0; t < o_.trajs.size(); ++t) {
      std::vector<double> per_draw, rms;
      for (std::size_t k = 0; k < nd; ++k) {
        const BenchRun& r = runs[t * nd + k];
        rms.push_back(r.m.rms_m);
        per_draw.push_back(o_.objective == TuneObjective::kJ ? r.J : r.m.rms_m);
        e.saturated_max_pct = std::max(e.saturated_max_pct, r.sat_pct);
        if (!r.failure.empty()) {
          if (failed++ == 0)
            first_failure = fmt::format("{} on draw {}: {}", o_.trajs[t], k, r.failure);
        }
      }
      double fig = 0;
      if (o_.objective == TuneObjective::kP95) {
        fig = percentile(per_draw, 95);
      } else {
        for (double v : per_draw) fig += v / static_cast<double>(nd);
      }
      double mean_rms = 0;
      for (double v : rms) mean_rms += v / static_cast<double>(nd);
      e.traj_figures.push_back(fig);
      e.traj_rms_m.push_back(mean_rms);
    }
    if (failed > 0) {
      e.figure = kPenaltyFailed +
                 1e6 * 0.99 * static_cast<double>(failed) / static_cast<double>(runs.size());
      e.reason = fmt::format("{} of {} runs failed ({})", failed, runs.size(), first_failure);
      if (!loop_reason.empty()) e.reason += "; " + loop_reason;
      return e;
    }
    if (e.saturated_max_pct > o_.saturation_max_pct) {
      e.figure = kPenaltySaturated + 1e4 * std::min(e.saturated_max_pct, 99.0);
      e.reason = fmt::format("saturated {:.1f} % of the ticks (more than {:g} %)",
                             e.saturated_max_pct, o_.saturation_max_pct);
      if (!loop_reason.empty()) e.reason += "; " + loop_reason;
      return e;
    }
    double fig = 0;
    for (double v : e.traj_figures) fig += v / static_cast<double>(e.traj_figures.size());
    e.figure = fig;
    e.feasible = std::isfinite(fig);
    if (!e.feasible) {
      e.figure = kPenaltyFailed + 1e6 * 0.99;
      e.reason = "objective not finite";
      return e;
    }
    if (!loop_reason.empty()) {
      // An exterior penalty, continuous at the check's boundary (a 3e6 step there would wreck
      // BOBYQA's quadratic model of the objective); the point stays infeasible: never the best.
      e.feasible = false;
      e.figure = fig * (1.0 + kLoopPenaltyPerViolation * loop_violation);
      e.reason = loop_reason;
    }
    return e;
  }

 private:
  // "" when the gains pass the paper's conditions and the robot's safe bounds.
  std::string condition_failure(const GainsConfig& g) const {
    for (double v : values_of(g, o_.controller))
      if (!std::isfinite(v)) return "a gain is not finite";
    const GainReport rep = design_gains(g, &robot_);
    for (const GainCheck& c : rep.checks) {
      if (c.status == GainCheck::Status::kFail)
        return c.detail.empty() ? c.name : fmt::format("{} ({})", c.name, c.detail);
    }
    try {
      (void)to_wire(g);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return {};
  }

  // Every (trajectory, draw) run of the gains, in that order, over o_.jobs threads.
  std::vector<BenchRun> run_all(const GainsConfig& g) const {
    const std::size_t nd = o_.draws.size(), n = o_.trajs.size() * nd;
    std::vector<BenchRun> runs(n);
    std::atomic<std::size_t> next{0};
    std::mutex mu;
    std::size_t err_at = SIZE_MAX;
    std::exception_ptr err;
    auto worker = [&] {
      for (std::size_t i = next.fetch_add(1); i < n; i = next.fetch_add(1)) {
        try {
          runs[i] =
              bench_run(robot_, g, o_.controller, o_.draws[i % nd], o_.trajs[i / nd], o_.settings);
        } catch (...) {
          // The lowest failing run's error, whatever the thread order.
          const std::lock_guard lock(mu);
          if (i < err_at) {
            err_at = i;
            err = std::current_exception();
          }
        }
      }
    };
    const unsigned jobs = static_cast<unsigned>(std::clamp<std::size_t>(o_.jobs, 1, n));
    {
      std::vector<std::jthread> pool;
      for (unsigned j = 1; j < jobs; ++j) pool.emplace_back(worker);
      worker();
    }
    if (err) std::rethrow_exception(err);
    return runs;
  }

  const RobotConfig& robot_;
  const GainsConfig& start_;
  const TuneOptions& o_;
  double loop_s_ = 0;
  std::uint64_t loop_checks_ = 0, loop_failures_ = 0;
};

}  // namespace

const char* objective_name(TuneObjective o) {
  switch (o) {
    case TuneObjective::kRms:
      return "rms";
    case TuneObjective::kP95:
      return "p95";
    case TuneObjective::kJ:
      return "J";
  }
  return "?";
}

std::vector<TuneParam> tune_space(Controller c) {
  if (tunes_h2(c)) {
    std::vector<TuneParam> p{{"alpha2", "sqrt(s/kg)", 0.02, 1.0},
                             {"g211", "1", 0.1, 20.0},
                             {"G222_11", "1/s", 1.0, 200.0},
                             {"G222_22", "1/s", 1.0, 200.0}};
    if (c == Controller::kH2i) p.push_back({"ki", "1/s", 0.3, 50.0});
    return p;
  }
  return {{"kx", "1/s", 0.5, 20.0},
          {"ky", "1/m^2", 5.0, 1000.0},
          {"ktheta", "1/m", 1.0, 100.0},
          {"kp", "V s/rad", 0.05, 5.0},
          {"ki", "V/rad", 0.5, 50.0}};
}

GainsConfig with_values(const GainsConfig& start, Controller c, const std::vector<double>& v) {
  GainsConfig g = start;
  g.controller = c;
  g.provenance.reset();
  if (tunes_h2(c)) {
    H2Weights w = weights_of(start);
    w.alpha2 = v.at(0);
    w.g211 = v.at(1);
    w.G222(0, 0) = v.at(2);
    w.G222(1, 1) = v.at(3);
    g.h2_weights = w;
    g.h2 = derive_h2(w);
    if (c == Controller::kH2i) g.h2i->ki = v.at(4);
  } else {
    g.kanayama.kx = v.at(0);
    g.kanayama.ky = v.at(1);
    g.kanayama.ktheta = v.at(2);
    g.pi.kp = v.at(3);
    g.pi.ki = v.at(4);
  }
  return g;
}

TuneResult tune(const RobotConfig& robot, const GainsConfig& start, const TuneOptions& o) {
  if (o.budget == 0) throw ConfigError("--budget: must be at least 1 evaluation");
  if (o.draws.empty()) throw ConfigError("tune: no draws of the scenario");
  if (o.controller == Controller::kH2i && !start.h2i)
    throw ConfigError("--controller h2i: the start gains have no \"h2i\" block {\"ki\", \"fmax\"}");
  if (tunes_h2(o.controller) && !start.h2_weights && !(start.h2.alpha2 > 0))
    throw ConfigError("tune: the start gains' H2 alpha2 must be positive");
  const auto wall0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  };

  TuneResult res;
  res.params = tune_space(o.controller);
  const std::size_t n = res.params.size();
  // J is measured with the start's weights at every point (BenchSettings::cost_gains).
  TuneOptions opts = o;
  if (!opts.settings.cost_gains) opts.settings.cost_gains = start;
  if (opts.loop_check) opts.loop_check->validate();
  Evaluator ev(robot, start, opts);

  res.start = ev.evaluate(values_of(start, o.controller));
  res.start.index = 0;
  res.trace.push_back(res.start);
  res.best = res.start;

  std::vector<double> lo(n), hi(n), x(n), step(n);
  for (std::size_t i = 0; i < n; ++i) {
    lo[i] = std::log(res.params[i].lo);
    hi[i] = std::log(res.params[i].hi);
    // Outside the box (or not positive: NaN), the start is moved to the nearest bound.
    const double v = res.start.values[i];
    x[i] = v > 0 ? std::clamp(std::log(v), lo[i], hi[i]) : lo[i];
    // A factor of ~1.6 at first, at most a quarter of the box.
    step[i] = std::min(0.5, 0.25 * (hi[i] - lo[i]));
  }

  // Points already evaluated (the start, a point NLopt asks for twice), by their exact values.
  std::map<std::vector<double>, double> cache;
  cache[res.start.values] = res.start.figure;
  std::exception_ptr err;
  auto objective = [&](const std::vector<double>& lx) -> double {
    ++res.calls;
    std::vector<double> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = std::exp(lx[i]);
    if (const auto it = cache.find(v); it != cache.end()) return it->second;
    TuneEval e;
    try {
      e = ev.evaluate(v);
    } catch (...) {
      err = std::current_exception();
      throw nlopt::forced_stop();
    }
    e.index = res.trace.size();
    cache[v] = e.figure;
    if (better(e, res.best)) res.best = e;
    res.trace.push_back(e);
    if (o.on_eval) o.on_eval(e, res.best, elapsed());
    return e.figure;
  };

  nlopt::opt opt(o.algorithm == "sbplx" ? nlopt::LN_SBPLX : nlopt::LN_BOBYQA,
                 static_cast<unsigned>(n));
  nlopt::srand(o.seed);
  opt.set_lower_bounds(lo);
  opt.set_upper_bounds(hi);
  opt.set_initial_step(step);
  opt.set_maxeval(static_cast<int>(std::min<std::uint64_t>(o.budget, 1'000'000)));
  opt.set_xtol_abs(1e-3);
  opt.set_ftol_rel(1e-4);
  using Fn = decltype(objective);
  opt.set_min_objective([](const std::vector<double>& lx, std::vector<double>&,
                           void* data) -> double { return (*static_cast<Fn*>(data))(lx); },
                        &objective);
  double fmin = 0;
  nlopt::result r = nlopt::FAILURE;
  try {
    r = opt.optimize(x, fmin);
    res.stop = stop_text(r);
  } catch (const nlopt::forced_stop&) {
    if (err) std::rethrow_exception(err);
    res.stop = "stopped";
  } catch (const nlopt::roundoff_limited&) {
    res.stop = "stopped: roundoff limited (no further progress)";
  } catch (const std::runtime_error& e) {
    // NLopt reports a generic failure this way; the best point so far stands.
    res.stop = fmt::format("stopped: {}", e.what());
  }
  if (err) std::rethrow_exception(err);
  res.best_gains = with_values(start, o.controller, res.best.values);
  res.wall_s = elapsed();
  res.loop_check_s = ev.loop_s();
  res.loop_checks = ev.loop_checks();
  res.loop_failures = ev.loop_failures();
  return res;
}

}  // namespace ground::cli
