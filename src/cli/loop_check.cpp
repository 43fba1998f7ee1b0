#include "loop_check.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <numbers>
#include <thread>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "ground/emu/inprocess.hpp"
#include "ground/emu/robot.hpp"
#include "ground/emu/scenario.hpp"
#include "ground/error.hpp"
#include "ground/session.hpp"
#include "ground/session/requests.hpp"
#include "ground/trajectory_spec.hpp"

namespace ground::cli {

void LoopCheckOptions::validate() const {
  auto bad = [](const char* name, double v, const char* range) {
    return ConfigError(fmt::format("loop check: {} {}: not in {}", name, v, range));
  };
  if (control_period_ms) {
    const double p = *control_period_ms;
    if (!std::isfinite(p) || p < 5 || p > 50)
      throw bad("control period", p, "[5, 50] ms (the robot's range)");
    if (p != std::floor(p))
      throw ConfigError(fmt::format(
          "loop check: control period {} ms: not a whole number of ms (SET_PARAMS)", p));
  }
  if (!std::isfinite(actuation_delay_ms) || actuation_delay_ms < 0 || actuation_delay_ms > 1000)
    throw bad("actuation delay", actuation_delay_ms, "[0, 1000] ms");
  if (!std::isfinite(threshold) || threshold <= 0 || threshold > 2)
    throw bad("threshold", threshold, "(0, 2]");
  if (!std::isfinite(pulse_v) || pulse_v <= 0 || pulse_v > 6)
    throw bad("pulse", pulse_v, "(0, 6] V");
  if (!std::isfinite(settle_s) || settle_s < 1 || settle_s > 60)
    throw bad("settle time", settle_s, "[1, 60] s");
  if (!std::isfinite(horizon_s) || horizon_s <= 0 || horizon_s > 30)
    throw bad("horizon", horizon_s, "(0, 30] s");
}

bool LoopCheck::ok() const {
  return std::all_of(cases.begin(), cases.end(), [](const LoopCase& c) { return c.ok(); });
}

std::string LoopCheck::reason() const {
  std::string out;
  for (const LoopCase& c : cases) {
    for (const std::string& f : c.failures) {
      if (!out.empty()) out += "; ";
      out += c.name + ": " + f;
    }
  }
  return out;
}

namespace {

constexpr int kOutputs = 7;  // C along, C across the nominal heading, theta, v, omega, V_l, V_r
using Sample = std::array<double, kOutputs>;

struct Trace {
  std::vector<Sample> y;      // y_0 (the pulse's tick) .. y_N
  std::vector<double> theta;  // the true heading at each (to rotate C's difference)
  int saturated_ticks = 0;
  double max_err_m = 0;
  bool running = true;  // the firmware ran the trajectory through the whole window
};

struct Setup {
  RobotConfig robot;  // as told (fine encoders, the period)
  GainsConfig gains;
  emu::Scenario scenario;
  TrajectorySpec spec;
  double settle_s = 0;
  int ticks = 0;  // N
  emu::Micros period_us = 0;
};

// One session up to the end of the window; pulse of `volts` on wheel (0 left, 1 right; -1
// none) over one control period from the first tick past settle_s.
Trace simulate(const Setup& su, int wheel, double volts) {
  SessionConfig cfg;
  const Pose2 origin{};
  cfg.trajectory = make_trajectory(su.spec, &origin);
  const TrajectorySpec spec = su.spec;
  cfg.anchor_reference = [spec](const Pose2& p) -> std::shared_ptr<const Trajectory> {
    return make_trajectory(spec, &p);
  };
  cfg.params = to_wire(su.robot);
  cfg.gains = to_wire(su.gains);
  Session session(cfg);
  emu::EmuRobot bot(su.scenario);
  emu::InProcessRun run(session, bot, su.scenario);
  Trace tr;
  const emu::Micros T = su.period_us;
  // Handshake, prefill, START and settle_s of trajectory: well inside this.
  const emu::Micros limit =
      static_cast<emu::Micros>((su.settle_s + 10.0) * 1e6) + (su.ticks + 2) * T;
  emu::Micros t_a = -1;  // the pulse's tick
  std::uint32_t sat0 = 0;
  for (emu::Micros t = 0; t < limit && !session.done(); t += emu::EmuRobot::kPlantPeriodUs) {
    if (wheel >= 0 && t_a >= 0) {
      if (t == t_a) bot.set_input_disturbance(wheel == 0 ? volts : 0.0, wheel == 1 ? volts : 0.0);
      if (t == t_a + T) bot.set_input_disturbance(0, 0);
    }
    run.advance_to(t);
    if (!bot.ticked_now()) continue;
    const emu::Truth x = bot.truth();
    const fw_state& fw = bot.firmware();
    if (t_a < 0) {
      if (x.has_ref && fw_robot_state(&fw) == RL_ST_RUNNING && x.traj_time_s >= su.settle_s) {
        t_a = t + T;
        sat0 = fw_get_stats(&fw)->saturated_ticks;
      }
      continue;
    }
    if (t < t_a) continue;
    if (!x.has_ref || fw_robot_state(&fw) != RL_ST_RUNNING) tr.running = false;
    tr.y.push_back({x.cx, x.cy, x.theta, x.v, x.omega, x.volts_left, x.volts_right});
    tr.theta.push_back(x.theta);
    tr.max_err_m = std::isfinite(x.err_m) ? std::max(tr.max_err_m, x.err_m) : HUGE_VAL;
    if (static_cast<int>(tr.y.size()) == su.ticks + 1) break;
  }
  if (static_cast<int>(tr.y.size()) != su.ticks + 1) tr.running = false;
  tr.saturated_ticks = static_cast<int>(fw_get_stats(&bot.firmware())->saturated_ticks - sat0);
  return tr;
}

// A case's three runs: the nominal, the pulse on the left wheel, on the right.
struct CaseTraces {
  Trace nom, pl, pr;
};

// Markov parameters Y_k = (y_k(pulsed) - y_k(nominal)) / volts, k = 1..N (the traces' length),
// with C's difference rotated into the nominal's heading.
std::vector<Eigen::MatrixXd> markov(const CaseTraces& t, double volts) {
  const std::size_t N = t.nom.y.size() - 1;
  std::vector<Eigen::MatrixXd> Y(N, Eigen::MatrixXd::Zero(kOutputs, 2));
  for (int w = 0; w < 2; ++w) {
    const Trace& p = w == 0 ? t.pl : t.pr;
    for (std::size_t k = 1; k <= N; ++k) {
      const Sample& a = p.y[k];
      const Sample& b = t.nom.y[k];
      const double c = std::cos(t.nom.theta[k]), s = std::sin(t.nom.theta[k]);
      const double dx = a[0] - b[0], dy = a[1] - b[1];
      Eigen::VectorXd d(kOutputs);
      d << c * dx + s * dy, -s * dx + c * dy, a[2] - b[2], a[3] - b[3], a[4] - b[4], a[5] - b[5],
          a[6] - b[6];
      Y[k - 1].col(w) = d / volts;
    }
  }
  return Y;
}

// RMS of the (scaled) Markov parameters over k in (to - n, to].
double window_rms(const std::vector<Eigen::MatrixXd>& Y, const Eigen::VectorXd& scale, int to,
                  int n) {
  double e = 0;
  for (int k = to - n; k < to; ++k)
    e += (scale.asDiagonal() * Y[static_cast<std::size_t>(k)]).squaredNorm();
  return std::sqrt(e / n);
}

// Each mode's share of the response: the energy of its own term C v_i lambda_i^(k-1) w_i^T B over
// the N Markov parameters, over the response's energy (A = V diag(lambda) V^-1, w_i^T the rows
// of V^-1). Not finite (a defective A): infinity, which counts as carried. Each with its
// eigenvalue, in the eigensolver's order.
std::vector<std::pair<std::complex<double>, double>> energy_shares(
    const EraModel& m, const std::vector<Eigen::MatrixXd>& Y) {
  std::vector<std::pair<std::complex<double>, double>> out;
  if (m.order == 0) return out;
  const Eigen::EigenSolver<Eigen::MatrixXd> es(m.A, true);
  const Eigen::MatrixXcd V = es.eigenvectors();
  const Eigen::MatrixXcd W = V.fullPivLu().inverse();
  double total = 0;
  for (const auto& y : Y) total += y.squaredNorm();
  for (Eigen::Index i = 0; i < m.A.rows(); ++i) {
    const double lam2 = std::norm(es.eigenvalues()(i));
    const double cv = (m.C.cast<std::complex<double>>() * V.col(i)).squaredNorm();
    const double wb = (W.row(i) * m.B.cast<std::complex<double>>()).squaredNorm();
    double sum = 0, p = 1;
    for (std::size_t k = 0; k < Y.size(); ++k, p *= lam2) sum += p;
    const double share = total > 0 ? cv * wb * sum / total : 0.0;
    out.emplace_back(es.eigenvalues()(i), std::isfinite(share) ? share : HUGE_VAL);
  }
  return out;
}

// What a case's runs gave: the report so far, and what the judgement needs of them.
struct Analysis {
  LoopCase out;
  Eigen::VectorXd scale;  // per-output 1 / RMS of the response
  struct Pole {
    double magnitude;
    bool weak, oscillates;  // analyse()
  };
  std::vector<Pole> growth;  // the fitted |lambda| >= 1 (to confirm by the longer runs)
  double judged = 0;         // max |lambda| of the resolved modes the response carries
  bool linear = false;       // no run saturated, none faulted
};

Analysis analyse(const std::string& name, const Setup& su, const LoopCheckOptions& opt,
                 const CaseTraces& traces, double pulse_v) {
  Analysis an;
  LoopCase& out = an.out;
  out.name = name;
  {
    const Pose2 origin{};
    out.what = make_trajectory(su.spec, &origin)->describe();
  }
  out.ticks = su.ticks;
  out.pulse_v = pulse_v;
  const Trace& nom = traces.nom;
  const Trace& pl = traces.pl;
  const Trace& pr = traces.pr;
  out.nominal_err_m = nom.max_err_m;
  out.saturated_ticks = nom.saturated_ticks + pl.saturated_ticks + pr.saturated_ticks;
  if (!nom.running || !pl.running || !pr.running) {
    out.failures.push_back("faulted (the robot was not running the trajectory through the window)");
    return an;
  }
  if (!(nom.max_err_m <= opt.diverged_m)) {
    out.failures.push_back(fmt::format("diverged (nominal true error {:.3g} m > {:.3g} m)",
                                       nom.max_err_m, opt.diverged_m));
  }
  if (out.saturated_ticks > 0) {
    out.failures.push_back(
        fmt::format("saturated ({} of {} window ticks of the three runs with a wheel at the "
                    "supply: not the linear loop)",
                    out.saturated_ticks, 3 * (su.ticks + 1)));
  }
  const int N = su.ticks;
  std::vector<Eigen::MatrixXd> Y = markov(traces, pulse_v);
  // Each output scaled by its RMS over the response: metres, radians and volts alike.
  Eigen::VectorXd rms = Eigen::VectorXd::Zero(kOutputs);
  for (const auto& y : Y) rms += y.rowwise().squaredNorm();
  for (int i = 0; i < kOutputs; ++i) {
    const double r = std::sqrt(rms(i) / (2.0 * N));
    rms(i) = r > 0 ? 1.0 / r : 0.0;
  }
  an.scale = rms;
  for (auto& y : Y) y = rms.asDiagonal() * y;
  EraOptions eo;
  eo.rows = eo.cols = std::min(60, (N - 1) / 2);
  eo.max_order = std::min(24, 2 * eo.cols);
  const EraModel m = era(Y, eo);
  out.order = m.order;
  out.fit_residual = m.fit_residual;
  out.fitted_radius = m.spectral_radius();
  // The eigenvalues by descending |lambda|, each with its share (EraModel's are sorted alike).
  {
    std::vector<std::pair<std::complex<double>, double>> modes = energy_shares(m, Y);
    std::stable_sort(modes.begin(), modes.end(), [](const auto& a, const auto& b) {
      return std::abs(a.first) > std::abs(b.first);
    });
    for (const auto& [l, e] : modes) {
      out.eigenvalues.push_back(l);
      out.energy_shares.push_back(e);
    }
  }
  // A stable pole that does not halve over the whole response (|lambda|^N > 1/2) is not
  // resolved by it (a slow drift fits it as well): reported, judged only at >= 1; unless it
  // oscillates through half a cycle or more within the response (|arg lambda| N >= pi: a
  // lightly damped oscillation, plain to see, whose decay the window does not pin down). A mode
  // that carries less than kMinEnergyShare of the response is not in it (a fitting artefact,
  // or a mode the wheels' volts neither move nor see): reported, not judged.
  const double unresolved = std::pow(0.5, 1.0 / N);
  for (std::size_t i = 0; i < out.eigenvalues.size(); ++i) {
    const double a = std::abs(out.eigenvalues[i]);
    const bool weak = out.energy_shares[i] < LoopCheckOptions::kMinEnergyShare;
    const bool oscillates = std::abs(std::arg(out.eigenvalues[i])) * N >= std::numbers::pi;
    if (a >= 1.0) {
      an.growth.push_back({a, weak, oscillates});
    } else if (weak) {
      out.weak_modes.push_back(a);
    } else if (a >= unresolved && !oscillates) {
      out.slow_modes.push_back(a);
      out.spectral_radius = std::max(out.spectral_radius, a);
    } else {
      out.spectral_radius = std::max(out.spectral_radius, a);
      an.judged = std::max(an.judged, a);
    }
  }
  an.linear = out.failures.empty();
  return an;
}

// A fitted pole >= 1 is confirmed when the response grows at least this much from the end of
// the window to the end of the longer runs (3 windows on): an exponential mode above
// 2^(1/(3 N)) per tick (1.0015 at 150 ticks) does. A constant (the dead-reckoned position's
// lateral offset the pulse left: |lambda| = 1, nothing corrects it) or a creeping drift does
// not.
constexpr double kConfirmedGrowth = 2.0;

// The judgement of a case (header comment). `confirm`: the case's runs over kConfirmFactor x
// the window, made when the fit has a pole >= 1 and the loop was linear; null when none was
// made or they saturated (`confirm_saturated`: a pulsed one did, the nominal not) or faulted.
void judge(Analysis& an, const LoopCheckOptions& opt, const CaseTraces* confirm,
           bool confirm_saturated) {
  LoopCase& out = an.out;
  double grows = 0;
  for (const Analysis::Pole& p : an.growth) grows = std::max(grows, p.magnitude);
  bool undamped = false;  // a refuted pole that is an oscillation the response carries
  if (!an.growth.empty()) {
    bool unstable = true;  // a saturated or faulted loop: the fit's word stands
    std::string how = confirm_saturated ? "; the longer runs drive a wheel to the supply" : "";
    if (confirm) {
      const std::vector<Eigen::MatrixXd> Y = markov(*confirm, out.pulse_v);
      const int n = out.ticks, w = std::max(10, n / 10), longer = static_cast<int>(Y.size());
      const double early = window_rms(Y, an.scale, n, w);
      const double late = window_rms(Y, an.scale, longer, w);
      out.confirm_ticks = longer;
      out.confirm_growth = early > 0 ? late / early : (late > 0 ? HUGE_VAL : 0.0);
      unstable = !(out.confirm_growth < kConfirmedGrowth);
      how = fmt::format("; over {} ticks its response grows x{:.3g} from tick {} on", longer,
                        out.confirm_growth, n);
    }
    if (unstable) {
      out.spectral_radius = std::max(out.spectral_radius, grows);
      out.failures.push_back(fmt::format("unstable (max |lambda| {:.4f} >= 1{})", grows, how));
    } else {
      // Not growing. A drift (a real pole) or a mode not in the response is left out; an
      // oscillation the response carries is judged: it neither grows nor decays.
      for (const Analysis::Pole& p : an.growth) {
        if (!p.weak && p.oscillates) {
          undamped = true;
          out.spectral_radius = std::max(out.spectral_radius, p.magnitude);
          an.judged = std::max(an.judged, p.magnitude);
        } else {
          out.refuted_modes.push_back(p.magnitude);
        }
      }
      std::sort(out.refuted_modes.begin(), out.refuted_modes.end(), std::greater<>());
    }
  }
  if (undamped && an.judged >= 1.0) {
    out.failures.push_back(fmt::format(
        "undamped (max |lambda| {:.4f}: an oscillation that over {} ticks neither grows nor "
        "decays, x{:.3g})",
        an.judged, out.confirm_ticks, out.confirm_growth));
  } else if (out.spectral_radius < 1.0 && an.judged >= opt.threshold) {
    out.failures.push_back(
        fmt::format("nearly unstable (max |lambda| {:.4f} >= {:.4g})", an.judged, opt.threshold));
  }
  out.margin = 1.0 - out.spectral_radius;
}

// Runs the sessions of `jobs` over `threads` threads into their slots (each a function of its
// setup alone: the same result for any thread count); the first job's exception is rethrown.
struct Job {
  const Setup* setup;
  int wheel;  // -1 nominal, 0 left, 1 right
  double volts;
  Trace* out;
};

void run_jobs(const std::vector<Job>& jobs, unsigned threads) {
  std::atomic<std::size_t> next{0};
  std::mutex mu;
  std::size_t err_at = jobs.size();
  std::exception_ptr err;
  auto worker = [&] {
    for (std::size_t i = next.fetch_add(1); i < jobs.size(); i = next.fetch_add(1)) {
      try {
        *jobs[i].out = simulate(*jobs[i].setup, jobs[i].wheel, jobs[i].volts);
      } catch (...) {
        const std::lock_guard lock(mu);
        if (i < err_at) {
          err_at = i;
          err = std::current_exception();
        }
      }
    }
  };
  {
    std::vector<std::jthread> pool;
    const auto n = static_cast<unsigned>(std::min<std::size_t>(jobs.size(), 6));
    for (unsigned j = 1; j < std::clamp(threads, 1u, std::max(n, 1u)); ++j)
      pool.emplace_back(worker);
    worker();
  }
  if (err) std::rethrow_exception(err);
}

}  // namespace

LoopCheck check_loop(const RobotConfig& robot, const GainsConfig& gains, Controller c,
                     const LoopCheckOptions& opt) {
  opt.validate();
  if (c == Controller::kH2i && !gains.h2i)
    throw ConfigError("loop check: controller h2i needs the gains' \"h2i\" block");
  const auto wall0 = std::chrono::steady_clock::now();
  Setup su;
  su.gains = gains;
  su.gains.controller = c;
  su.robot = robot;
  su.robot.encoder_cpr = LoopCheckOptions::kEncoderCpr;
  if (opt.control_period_ms)
    su.robot.control_period_ms = static_cast<std::uint16_t>(*opt.control_period_ms);
  // The telemetry may not be faster than the control loop (PROTOCOL.md 7.5).
  su.robot.telemetry_period_ms = std::max(su.robot.telemetry_period_ms, su.robot.control_period_ms);
  su.scenario = emu::ideal_scenario(su.robot);
  su.scenario.name = "loop check (nominal)";
  su.scenario.encoder_cpr = LoopCheckOptions::kEncoderCpr;
  su.scenario.actuation_delay_ms = opt.actuation_delay_ms;
  su.period_us = static_cast<emu::Micros>(su.robot.control_period_ms) * 1000;
  su.settle_s = opt.settle_s;
  su.ticks = std::max(
      LoopCheckOptions::kMinTicks,
      static_cast<int>(std::lround(opt.horizon_s * 1e6 / static_cast<double>(su.period_us))));
  LoopCheck out;
  out.controller = c;
  out.control_period_ms = su.robot.control_period_ms;
  out.actuation_delay_ms = opt.actuation_delay_ms;
  out.threshold = opt.threshold;
  out.pulse_v = opt.pulse_v;
  // The straight line at the cruise speed (the trajectories' default), long enough to cruise
  // through the window; the configured circle (config/trajectories' defaults, one lap).
  TrajectorySpec line;
  line.kind = TrajectoryKind::kLine;
  line.length_m = 20.0;
  TrajectorySpec circle;
  circle.kind = TrajectoryKind::kCircle;
  std::array<Setup, 2> setups{su, su};
  setups[0].spec = line;
  setups[1].spec = circle;
  const std::array<const char*, 2> names{"line", "circle"};
  // The six runs (two cases x nominal, left pulse, right pulse).
  std::array<CaseTraces, 2> traces;
  std::array<double, 2> pulse{opt.pulse_v, opt.pulse_v};
  {
    std::vector<Job> jobs;
    for (std::size_t k = 0; k < 2; ++k) {
      jobs.push_back({&setups[k], -1, 0.0, &traces[k].nom});
      jobs.push_back({&setups[k], 0, pulse[k], &traces[k].pl});
      jobs.push_back({&setups[k], 1, pulse[k], &traces[k].pr});
    }
    run_jobs(jobs, opt.jobs);
  }
  // A pulse that saturates a wheel where the nominal does not is too large for the linear loop
  // (a longer control period holds it longer): halved, up to kPulseHalvings times.
  for (int h = 0; h < LoopCheckOptions::kPulseHalvings; ++h) {
    std::vector<Job> jobs;
    for (std::size_t k = 0; k < 2; ++k) {
      const CaseTraces& t = traces[k];
      if (t.nom.saturated_ticks == 0 && t.nom.running &&
          t.pl.saturated_ticks + t.pr.saturated_ticks > 0) {
        pulse[k] /= 2;
        jobs.push_back({&setups[k], 0, pulse[k], &traces[k].pl});
        jobs.push_back({&setups[k], 1, pulse[k], &traces[k].pr});
      }
    }
    if (jobs.empty()) break;
    run_jobs(jobs, opt.jobs);
  }
  std::array<Analysis, 2> an;
  for (std::size_t k = 0; k < 2; ++k)
    an[k] = analyse(names[k], setups[k], opt, traces[k], pulse[k]);
  // A fitted pole >= 1 in a linear loop is confirmed, or refuted, by the same runs over
  // kConfirmFactor x the window: an unstable mode grows there, whatever its share of the
  // response in the window (ERA fits a spurious one beside a slow mode).
  std::array<Setup, 2> longer = setups;
  std::array<CaseTraces, 2> confirm;
  std::array<bool, 2> confirming{false, false};
  {
    std::vector<Job> jobs;
    for (std::size_t k = 0; k < 2; ++k) {
      if (an[k].growth.empty() || !an[k].linear) continue;
      confirming[k] = true;
      longer[k].ticks = setups[k].ticks * LoopCheckOptions::kConfirmFactor;
      jobs.push_back({&longer[k], -1, 0.0, &confirm[k].nom});
      jobs.push_back({&longer[k], 0, pulse[k], &confirm[k].pl});
      jobs.push_back({&longer[k], 1, pulse[k], &confirm[k].pr});
    }
    if (!jobs.empty()) run_jobs(jobs, opt.jobs);
  }
  for (std::size_t k = 0; k < 2; ++k) {
    const CaseTraces& t = confirm[k];
    // Runs that saturate (the pulse's response grew to the supply) or fault leave the fit's word.
    const bool ran = confirming[k] && t.nom.running && t.pl.running && t.pr.running;
    const bool saturated =
        ran && t.nom.saturated_ticks == 0 && t.pl.saturated_ticks + t.pr.saturated_ticks > 0;
    const bool usable =
        ran && t.nom.saturated_ticks + t.pl.saturated_ticks + t.pr.saturated_ticks == 0;
    judge(an[k], opt, usable ? &t : nullptr, saturated);
    out.cases.push_back(std::move(an[k].out));
  }
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return out;
}

LoopCheckOptions loop_check_options(const LoopArgs& a, const RobotConfig& robot, double delay_ms) {
  LoopCheckOptions o;
  o.control_period_ms = a.control_period_ms;
  const double period = a.control_period_ms.value_or(robot.control_period_ms);
  o.actuation_delay_ms = delay_ms;
  if (a.actuation_delay_ms) o.actuation_delay_ms = *a.actuation_delay_ms;
  if (a.actuation_delay_ticks) o.actuation_delay_ms = *a.actuation_delay_ticks * period;
  if (!a.control_period_ms && robot.control_period_ms != 0)
    o.control_period_ms = robot.control_period_ms;
  if (a.threshold) o.threshold = *a.threshold;
  return o;
}

namespace {

std::string magnitudes(const LoopCase& c, std::size_t n) {
  std::string out;
  // Complex pairs once: |lambda| of a pair is one magnitude with "(x2)".
  std::size_t shown = 0;
  for (std::size_t i = 0; i < c.eigenvalues.size() && shown < n; ++i) {
    const auto& l = c.eigenvalues[i];
    const bool pair =
        l.imag() != 0 && i + 1 < c.eigenvalues.size() && c.eigenvalues[i + 1] == std::conj(l);
    if (!out.empty()) out += ", ";
    out += fmt::format("{:.4f}", std::abs(l));
    if (pair) {
      out += fmt::format(" (pair, {:+.3g} rad/tick)", std::abs(std::arg(l)));
      ++i;
    }
    ++shown;
  }
  return out.empty() ? "none" : out;
}

}  // namespace

std::vector<std::string> loop_check_text(const LoopCheck& r) {
  std::vector<std::string> out;
  out.push_back(fmt::format(
      "discrete-time loop ({}, control period {:g} ms, actuation delay {:g} ms; identified on "
      "the nominal emulator: one-tick volt pulse per wheel, ERA):",
      detail::controller_display_name(static_cast<std::uint8_t>(r.controller)), r.control_period_ms,
      r.actuation_delay_ms));
  for (const LoopCase& c : r.cases) {
    out.push_back(fmt::format(
        "  [{}] {} ({}): max |lambda| {:.4f}, margin {:.4f} (fails at >= {:g})",
        c.ok() ? "pass" : "FAIL", c.name, c.what, c.spectral_radius, c.margin, r.threshold));
    out.push_back(fmt::format("      |lambda|: {}", magnitudes(c, 6)));
    out.push_back(fmt::format(
        "      model order {}, fit residual {:.2g} %, {} ticks, nominal error up to {:.3g} mm, "
        "{} saturated ticks",
        c.order, 100 * c.fit_residual, c.ticks, 1000 * c.nominal_err_m, c.saturated_ticks));
    if (c.pulse_v > 0 && c.pulse_v < r.pulse_v) {
      out.push_back(fmt::format(
          "      pulse {:g} V (the {:g} V one saturated a wheel where the nominal does not)",
          c.pulse_v, r.pulse_v));
    }
    if (!c.refuted_modes.empty()) {
      std::string l;
      for (double a : c.refuted_modes) l += fmt::format("{}{:.4f}", l.empty() ? "" : ", ", a);
      out.push_back(fmt::format(
          "      fitted |lambda| {} >= 1 refuted: over {} ticks the response changes x{:.3g} from "
          "tick {} on (an unstable mode at least doubles there; not judged)",
          l, c.confirm_ticks, c.confirm_growth, c.ticks));
    }
    for (double a : c.weak_modes) {
      if (a < 1.0 && a > c.spectral_radius) {
        out.push_back(fmt::format(
            "      weak pole |lambda| {:.4f}: under {:g} % of the response's energy, not judged", a,
            100 * LoopCheckOptions::kMinEnergyShare));
      }
    }
    for (double a : c.slow_modes) {
      out.push_back(fmt::format(
          "      slow pole |lambda| {:.4f}: it does not halve within the {} ticks (a drift fits it "
          "as well), not judged below 1",
          a, c.ticks));
    }
    if (c.fit_residual > 0.1 || c.saturated_ticks > 0) {
      out.push_back(
          "      (not a linear response: the model misses much of it or a wheel saturated; the "
          "eigenvalues are indicative only)");
    }
    for (const std::string& f : c.failures) out.push_back("      " + f);
  }
  out.push_back(fmt::format("  (the check took {:.2f} s)", r.wall_s));
  return out;
}

nlohmann::json loop_check_json(const LoopCheck& r) {
  nlohmann::json cases = nlohmann::json::array();
  auto finite = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  for (const LoopCase& c : r.cases) {
    nlohmann::json eig = nlohmann::json::array();
    nlohmann::json mag = nlohmann::json::array();
    for (const auto& l : c.eigenvalues) {
      eig.push_back({l.real(), l.imag()});
      mag.push_back(std::abs(l));
    }
    nlohmann::json shares = nlohmann::json::array();
    for (double e : c.energy_shares) shares.push_back(finite(e));
    cases.push_back({{"name", c.name},
                     {"trajectory", c.what},
                     {"pass", c.ok()},
                     {"failures", c.failures},
                     {"spectral_radius", finite(c.spectral_radius)},
                     {"margin", finite(c.margin)},
                     {"magnitudes", mag},
                     {"eigenvalues", eig},
                     {"order", c.order},
                     {"fitted_spectral_radius", finite(c.fitted_radius)},
                     {"energy_shares", shares},
                     {"unresolved_slow_magnitudes", c.slow_modes},
                     {"weak_magnitudes", c.weak_modes},
                     {"refuted_magnitudes", c.refuted_modes},
                     {"confirm_ticks", c.confirm_ticks},
                     {"confirm_growth", finite(c.confirm_growth)},
                     {"pulse_v", c.pulse_v},
                     {"fit_residual", finite(c.fit_residual)},
                     {"ticks", c.ticks},
                     {"saturated_ticks", c.saturated_ticks},
                     {"nominal_max_error_m", finite(c.nominal_err_m)}});
  }
  return {{"controller", controller_name(r.controller)},
          {"control_period_ms", r.control_period_ms},
          {"actuation_delay_ms", r.actuation_delay_ms},
          {"threshold", r.threshold},
          {"method", "era"},
          {"pass", r.ok()},
          {"reason", r.reason()},
          {"cases", cases},
          {"wall_s", r.wall_s}};
}

}  // namespace ground::cli
