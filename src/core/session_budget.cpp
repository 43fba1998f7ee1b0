#include <algorithm>
#include <cmath>

#include <fmt/core.h>

#include "ground/session/budget.hpp"
#include "ground/wire.hpp"

namespace ground::detail {

unsigned payload_bytes(std::uint8_t type, unsigned count) {
  rl_msg m{};
  m.type = type;
  if (type == RL_MSG_SETPOINTS) m.u.setpoints.count = static_cast<std::uint8_t>(count);
  return static_cast<unsigned>(rl_msg_payload_size(&m));
}

namespace {

std::string sum_text(std::uint8_t type, unsigned count = 1) {
  if (type == RL_MSG_SETPOINTS) {
    return fmt::format("{} + {} × {} + {} = {}", RL_SETPOINTS_HEADER, count, RL_SETPOINT_SIZE,
                       kFrameOverhead, frame_bytes(type, count));
  }
  return fmt::format("{} + {} = {}", payload_bytes(type), kFrameOverhead, frame_bytes(type));
}

std::string per_s(double r) {
  return std::fabs(r - std::round(r)) < 1e-9 ? fmt::format("{:.0f} /s", r)
                                             : fmt::format("{:.2f} /s", r);
}

void add(DirectionBudget& d, BudgetLine l) {
  d.bytes_per_s += l.bytes_per_s;
  d.lines.push_back(std::move(l));
}

}  // namespace

LinkBudget link_budget(const TrafficChoice& c) {
  LinkBudget b;
  const double telem_hz = 1000.0 / c.telemetry_period_ms;
  add(b.down,
      {fmt::format("TELEMETRY, every {} ms", c.telemetry_period_ms), sum_text(RL_MSG_TELEMETRY),
       per_s(telem_hz), telem_hz * frame_bytes(RL_MSG_TELEMETRY)});
  add(b.down, {fmt::format("PONG, every {:g} s", c.ping_interval_s), sum_text(RL_MSG_PONG),
               per_s(1.0 / c.ping_interval_s), frame_bytes(RL_MSG_PONG) / c.ping_interval_s});
  add(b.down, {"EVENT and ACK (rare)",
               fmt::format("{}, {}", frame_bytes(RL_MSG_EVENT), frame_bytes(RL_MSG_ACK)),
               fmt::format("≤ {:g} /s each", c.rare_per_s),
               c.rare_per_s * (frame_bytes(RL_MSG_EVENT) + frame_bytes(RL_MSG_ACK)), true});
  // A top-up goes when a frame's worth is due or send_interval has passed: frames of n samples
  // n / samples_hz apart, or shorter ones every send_interval when that is sooner.
  const double samples_hz = 1000.0 / c.sample_period_ms;
  const double frames_hz =
      std::min(samples_hz, std::max(samples_hz / c.samples_per_frame, 1.0 / c.send_interval_s));
  const double per_frame = samples_hz / frames_hz;
  const double stream =
      frames_hz * (RL_SETPOINTS_HEADER + kFrameOverhead) + samples_hz * RL_SETPOINT_SIZE;
  add(b.up, {fmt::format("SETPOINTS, {:g} samples/s in frames of {:g}", samples_hz, per_frame),
             fmt::format("{} + {:g} × {} + {} = {:g}", RL_SETPOINTS_HEADER, per_frame,
                         RL_SETPOINT_SIZE, kFrameOverhead,
                         RL_SETPOINTS_HEADER + kFrameOverhead + per_frame * RL_SETPOINT_SIZE),
             per_s(frames_hz), stream});
  if (c.repeat_fraction > 0) {
    add(b.up, {fmt::format("SETPOINTS resent (allowance {:g} %)", 100 * c.repeat_fraction),
               "as above", "", c.repeat_fraction * stream, true});
  }
  add(b.up, {fmt::format("PING, every {:g} s", c.ping_interval_s), sum_text(RL_MSG_PING),
             per_s(1.0 / c.ping_interval_s), frame_bytes(RL_MSG_PING) / c.ping_interval_s});
  // HEARTBEAT only when nothing else went out for heartbeat_idle: while setpoint frames go
  // more often than that, never.
  const double hb_hz = std::max(0.0, 1.0 / c.heartbeat_idle_s - frames_hz);
  add(b.up, {fmt::format("HEARTBEAT (only when idle for {:g} ms)", c.heartbeat_idle_s * 1000),
             sum_text(RL_MSG_HEARTBEAT), fmt::format("≤ {:g} /s", hb_hz),
             hb_hz * frame_bytes(RL_MSG_HEARTBEAT), true});
  return b;
}

std::string budget_table_markdown(const TrafficChoice& c, double byte_rate) {
  const LinkBudget b = link_budget(c);
  std::string out = "| traffic (defaults) | frame bytes | rate | bytes/s |\n|---|---|---|---|\n";
  auto direction = [&](const char* name, const DirectionBudget& d) {
    out += fmt::format("| **{}** | | | |\n", name);
    bool any_bound = false;
    for (const BudgetLine& l : d.lines) {
      out += fmt::format("| {} | {} | {} | {}{:.0f} |\n", l.what, l.bytes, l.rate,
                         l.bound ? "≤ " : "", l.bytes_per_s);
      any_bound = any_bound || l.bound;
    }
    out += fmt::format("| total | | | **{}{:.0f} = {:.1f} %** |\n", any_bound ? "≤ " : "",
                       d.bytes_per_s, 100.0 * d.bytes_per_s / byte_rate);
  };
  direction("robot → ground", b.down);
  direction("ground → robot", b.up);
  const double both = b.down.bytes_per_s + b.up.bytes_per_s;
  out += fmt::format(
      "\nBoth directions together: ≤ {:.0f} bytes/s, {:.1f} % of one direction's capacity.\n", both,
      100.0 * both / byte_rate);
  return out;
}

std::string LinkPlan::describe() const {
  return fmt::format(
      "{:.0f} B/s each way: telemetry every {} ms (robot -> ground {:.0f} B/s, {:.1f} %), "
      "setpoint samples every {} ms in frames of {} (ground -> robot {:.0f} B/s, {:.1f} %)",
      byte_rate, traffic.telemetry_period_ms, budget.down.bytes_per_s, 100 * down_fraction,
      traffic.sample_period_ms, traffic.samples_per_frame, budget.up.bytes_per_s,
      100 * up_fraction);
}

std::optional<LinkPlan> plan_link(const PlanRequest& r, std::string& why) {
  static constexpr unsigned kTelemetry[] = {20, 25, 40, 50, 100, 200, 250, 500, 1000};
  static constexpr unsigned kSamples[] = {20, 25, 40, 50, 100, 200, 250, 500, 1000};
  auto candidates = [](const auto& list, unsigned wanted, unsigned most) {
    std::vector<unsigned> out{wanted};
    for (unsigned p : list)
      if (p > wanted && p <= most) out.push_back(p);
    return out;
  };
  LinkPlan plan;
  plan.byte_rate = r.byte_rate;
  plan.traffic.telemetry_period_ms = r.telemetry_period_ms;
  plan.traffic.sample_period_ms = r.sample_period_ms;
  plan.traffic.samples_per_frame = r.samples_per_frame;
  // Each choice is judged by its worst 1 s window, not its mean: a window (t - 1 s, t] of a
  // stream of frames sent every 1/f s can hold one frame more than f (two at its ends), so the
  // mean plus one more frame of the stream must stay within the limit (at 19200 baud the
  // default-like choice of 957 B/s, 49.8 % on average, measured 50.8 % in its worst second).
  const double limit = r.max_fraction * r.byte_rate;
  bool down_ok = false;
  for (unsigned tp : candidates(kTelemetry, r.telemetry_period_ms, 1000)) {
    plan.traffic.telemetry_period_ms = tp;
    if (link_budget(plan.traffic).down.bytes_per_s + frame_bytes(RL_MSG_TELEMETRY) <= limit) {
      down_ok = true;
      break;
    }
  }
  bool up_ok = false;
  for (unsigned sp : candidates(kSamples, r.sample_period_ms,
                                std::max(r.sample_period_ms, r.max_sample_period_ms))) {
    for (unsigned n = r.samples_per_frame; n <= r.max_samples_per_frame && !up_ok; ++n) {
      plan.traffic.sample_period_ms = sp;
      plan.traffic.samples_per_frame = n;
      // The wanted choice keeps the session's top-up interval; any other tops up in whole frames.
      plan.traffic.send_interval_s = (sp == r.sample_period_ms && n == r.samples_per_frame)
                                         ? r.send_interval_s
                                         : n * sp / 1000.0;
      up_ok = link_budget(plan.traffic).up.bytes_per_s + frame_bytes(RL_MSG_SETPOINTS, n) <= limit;
    }
    if (up_ok) break;
  }
  plan.budget = link_budget(plan.traffic);
  plan.down_fraction = plan.budget.down.bytes_per_s / r.byte_rate;
  plan.up_fraction = plan.budget.up.bytes_per_s / r.byte_rate;
  plan.changed = plan.traffic.telemetry_period_ms != r.telemetry_period_ms ||
                 plan.traffic.sample_period_ms != r.sample_period_ms ||
                 plan.traffic.samples_per_frame != r.samples_per_frame;
  if (down_ok && up_ok) return plan;
  why = fmt::format(
      "the link's {:.0f} B/s each way cannot carry a run within {:.0f} % of the line: the leanest "
      "choice allowed, {}, needs robot -> ground {:.0f} B/s ({:.1f} %) and ground -> robot "
      "{:.0f} B/s ({:.1f} %)",
      r.byte_rate, 100 * r.max_fraction, plan.describe(), plan.budget.down.bytes_per_s,
      100 * plan.down_fraction, plan.budget.up.bytes_per_s, 100 * plan.up_fraction);
  return std::nullopt;
}

}  // namespace ground::detail
