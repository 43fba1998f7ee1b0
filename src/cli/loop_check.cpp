#include "loop_check.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>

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

LoopCase check_case(const std::string& name, const Setup& su, const LoopCheckOptions& opt,
                    const CaseTraces& traces) {
  LoopCase out;
  out.name = name;
  {
    const Pose2 origin{};
    out.what = make_trajectory(su.spec, &origin)->describe();
  }
  out.ticks = su.ticks;
  const Trace& nom = traces.nom;
  const Trace& pl = traces.pl;
  const Trace& pr = traces.pr;
  out.nominal_err_m = nom.max_err_m;
  out.saturated_ticks = nom.saturated_ticks + pl.saturated_ticks + pr.saturated_ticks;
  if (!nom.running || !pl.running || !pr.running) {
    out.failures.push_back("faulted (the robot was not running the trajectory through the window)");
    return out;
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
  // Markov parameters Y_k = (y_k(pulsed) - y_k(nominal)) / volts, k = 1..N.
  const int N = su.ticks;
  std::vector<Eigen::MatrixXd> Y(static_cast<std::size_t>(N), Eigen::MatrixXd::Zero(kOutputs, 2));
  for (int w = 0; w < 2; ++w) {
    const Trace& p = w == 0 ? pl : pr;
    for (int k = 1; k <= N; ++k) {
      const auto ks = static_cast<std::size_t>(k);
      const Sample& a = p.y[ks];
      const Sample& b = nom.y[ks];
      const double c = std::cos(nom.theta[ks]), s = std::sin(nom.theta[ks]);
      const double dx = a[0] - b[0], dy = a[1] - b[1];
      Eigen::VectorXd d(kOutputs);
      d << c * dx + s * dy, -s * dx + c * dy, a[2] - b[2], a[3] - b[3], a[4] - b[4], a[5] - b[5],
          a[6] - b[6];
      Y[ks - 1].col(w) = d / opt.pulse_v;
    }
  }
  // Each output scaled by its RMS over the response: metres, radians and volts alike.
  Eigen::VectorXd rms = Eigen::VectorXd::Zero(kOutputs);
  for (const auto& y : Y) rms += y.rowwise().squaredNorm();
  for (int i = 0; i < kOutputs; ++i) {
    const double r = std::sqrt(rms(i) / (2.0 * N));
    rms(i) = r > 0 ? 1.0 / r : 0.0;
  }
  for (auto& y : Y) y = rms.asDiagonal() * y;
  EraOptions eo;
  eo.rows = eo.cols = std::min(60, (N - 1) / 2);
  eo.max_order = std::min(24, 2 * eo.cols);
  const EraModel m = era(Y, eo);
  out.eigenvalues = m.eigenvalues;
  out.order = m.order;
  out.fit_residual = m.fit_residual;
  out.spectral_radius = m.spectral_radius();
  out.margin = 1.0 - out.spectral_radius;
  // A stable pole that does not halve over the whole response (|lambda|^N > 1/2) is not
  // resolved by it (a slow drift fits it as well): reported, judged only at >= 1.
  const double unresolved = std::pow(0.5, 1.0 / N);
  double judged = 0;
  for (const auto& l : out.eigenvalues) {
    const double a = std::abs(l);
    if (a < unresolved) {
      judged = std::max(judged, a);
    } else if (a < 1.0) {
      out.slow_modes.push_back(a);
    }
  }
  if (out.spectral_radius >= 1.0) {
    out.failures.push_back(fmt::format("unstable (max |lambda| {:.4f} >= 1)", out.spectral_radius));
  } else if (judged >= opt.threshold) {
    out.failures.push_back(
        fmt::format("nearly unstable (max |lambda| {:.4f} >= {:.4g})", judged, opt.threshold));
  }
  return out;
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
  // The six runs (two cases x nominal, left pulse, right pulse) are independent sessions, each a
  // function of its setup alone: over opt.jobs threads, into fixed slots (the same result).
  std::array<CaseTraces, 2> traces;
  std::array<Trace*, 6> slot{&traces[0].nom, &traces[0].pl, &traces[0].pr,
                             &traces[1].nom, &traces[1].pl, &traces[1].pr};
  std::atomic<int> next{0};
  std::mutex mu;
  int err_at = 6;
  std::exception_ptr err;
  auto worker = [&] {
    for (int i = next.fetch_add(1); i < 6; i = next.fetch_add(1)) {
      try {
        const int wheel = i % 3 - 1;
        *slot[static_cast<std::size_t>(i)] =
            simulate(setups[static_cast<std::size_t>(i / 3)], wheel, wheel < 0 ? 0.0 : opt.pulse_v);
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
    for (unsigned j = 1; j < std::clamp(opt.jobs, 1u, 6u); ++j) pool.emplace_back(worker);
    worker();
  }
  if (err) std::rethrow_exception(err);
  out.cases.push_back(check_case("line", setups[0], opt, traces[0]));
  out.cases.push_back(check_case("circle", setups[1], opt, traces[1]));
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
    cases.push_back({{"name", c.name},
                     {"trajectory", c.what},
                     {"pass", c.ok()},
                     {"failures", c.failures},
                     {"spectral_radius", finite(c.spectral_radius)},
                     {"margin", finite(c.margin)},
                     {"magnitudes", mag},
                     {"eigenvalues", eig},
                     {"order", c.order},
                     {"unresolved_slow_magnitudes", c.slow_modes},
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
