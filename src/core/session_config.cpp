// The session's configuration check and the names of its phases and outcomes.
#include <algorithm>
#include <optional>
#include <string>

#include <fmt/core.h>

#include "ground/error.hpp"
#include "ground/session.hpp"

namespace ground {

const char* phase_name(Phase p) {
  switch (p) {
    case Phase::kIdle:
      return "idle";
    case Phase::kHello:
      return "handshake";
    case Phase::kParams:
      return "params";
    case Phase::kGains:
      return "gains";
    case Phase::kResync:
      return "resync";
    case Phase::kPrefill:
      return "prefill";
    case Phase::kStart:
      return "start";
    case Phase::kRunning:
      return "running";
    case Phase::kStopping:
      return "stopping";
    case Phase::kLinkLost:
      return "link lost";
    case Phase::kDone:
      return "done";
  }
  return "?";
}

const char* outcome_name(Outcome o) {
  switch (o) {
    case Outcome::kPending:
      return "pending";
    case Outcome::kCompleted:
      return "completed";
    case Outcome::kLinkLost:
      return "link lost";
    case Outcome::kRefused:
      return "refused";
    case Outcome::kFaulted:
      return "faulted";
    case Outcome::kInterrupted:
      return "interrupted";
  }
  return "?";
}

void SessionConfig::validate() const {
  auto bad = [](const std::string& what) { throw ConfigError("session: " + what); };
  if (!trajectory) bad("no trajectory");
  if (!(trajectory->duration() > 0.0))
    bad(fmt::format("trajectory duration {} s must be > 0", trajectory->duration()));
  if (period_ms < 1 || period_ms > 1000)
    bad(fmt::format("period {} ms outside [1, 1000]", period_ms));
  if (!(lead_s > 0.0 && lead_s <= 10.0)) bad(fmt::format("lead {} s outside (0, 10]", lead_s));
  if (!(align_s >= 0.0 && align_s <= 30.0))
    bad(fmt::format("INS alignment {} s outside [0, 30]", align_s));
  if (samples_per_frame < 1 || samples_per_frame > RL_SETPOINTS_MAX)
    bad(fmt::format("samples per frame {} outside [1, {}]", samples_per_frame, RL_SETPOINTS_MAX));
  if (!(stop_decel_mps2 >= 0.05 && stop_decel_mps2 <= 10.0))
    bad(fmt::format("stop deceleration {} m/s^2 outside [0.05, 10]", stop_decel_mps2));
  if (hello_tries < 1 || ack_tries < 1) bad("tries must be >= 1");
  if (retry_interval_us <= 0 || link_timeout_us <= 0 || ping_interval_us <= 0 ||
      heartbeat_idle_us <= 0 || send_interval_us <= 0)
    bad("intervals must be > 0");
  std::uint8_t field = 0xFF;
  if (const rl_nack_reason r = rl_check_params(&params, &field); r != RL_NACK_NONE)
    bad(fmt::format("robot parameter '{}' is not accepted by the protocol's safe bounds: {}",
                    rl_params_field_name(field), rl_nack_reason_text(r)));
  if (const rl_nack_reason r = rl_check_gains(&gains, &field); r != RL_NACK_NONE)
    bad(fmt::format("gain '{}' is not accepted by the protocol's safe bounds: {}",
                    rl_gains_field_name(field), rl_nack_reason_text(r)));
}

std::optional<detail::LinkPlan> plan_session_link(SessionConfig& cfg, double byte_rate,
                                                  unsigned max_sample_period_ms, std::string& why) {
  detail::PlanRequest pr;
  pr.byte_rate = byte_rate;
  pr.telemetry_period_ms = cfg.params.telemetry_period_ms;
  pr.sample_period_ms = cfg.period_ms;
  pr.samples_per_frame = cfg.samples_per_frame;
  pr.send_interval_s = static_cast<double>(cfg.send_interval_us) / 1e6;
  pr.max_sample_period_ms = max_sample_period_ms;
  std::optional<detail::LinkPlan> plan = detail::plan_link(pr, why);
  if (!plan) return plan;
  cfg.params.telemetry_period_ms = static_cast<std::uint16_t>(plan->traffic.telemetry_period_ms);
  cfg.period_ms = static_cast<std::uint16_t>(plan->traffic.sample_period_ms);
  cfg.samples_per_frame = plan->traffic.samples_per_frame;
  cfg.send_interval_us = static_cast<Micros>(plan->traffic.send_interval_s * 1e6);
  cfg.link_byte_rate = plan->byte_rate;
  if (plan->changed) {
    cfg.lead_s = std::max(cfg.lead_s, 2.0 * plan->traffic.telemetry_period_ms / 1000.0 +
                                          plan->traffic.send_interval_s + 0.2);
  }
  return plan;
}

}  // namespace ground
