#include "ground/session.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/core.h>

#include "ground/derived_trajectory.hpp"
#include "ground/error.hpp"

namespace ground {
namespace {

constexpr Micros kNever = std::numeric_limits<Micros>::max();
constexpr double kLossWeight = 1.0 / 50.0;  // weight of one frame in the downlink loss average
constexpr double kMissTarget = 1e-6;        // chance a setpoint frame may miss its deadline
constexpr int kMaxCopies = 5;               // copies of one SETPOINTS frame at most
// HELLOs NACKed BAD_STATE waited for: 6 s, twice the robot's stop bound.
constexpr int kHelloBadStateTries = 20;
constexpr double kFailsafeDecelMps2 = 1.0;  // [m/s^2] watchdog and HELLO stops (PROTOCOL.md 8.7)

// SETPOINTS of n samples on the wire: payload 8 + 16 n, plus header, CRC, COBS and delimiter 8.
constexpr double setpoints_frame_bytes(unsigned n) {
  return 16.0 * n + 16.0;
}

bool moving_state(std::uint8_t s) {
  return s == RL_ST_ARMED || s == RL_ST_RUNNING || s == RL_ST_STOPPING;
}
bool at_rest_state(std::uint8_t s) {
  return s == RL_ST_READY || s == RL_ST_STOPPED || s == RL_ST_IDLE;
}

std::string nack_text(const wire::Nack& n) {
  std::string text = fmt::format("robot refused {}: {}", rl_type_name(n.acked_type),
                                 rl_nack_reason_text(n.reason));
  if (n.field != 0xFF) {
    const char* field = n.acked_type == RL_MSG_SET_PARAMS  ? rl_params_field_name(n.field)
                        : n.acked_type == RL_MSG_SET_GAINS ? rl_gains_field_name(n.field)
                                                           : "?";
    text += fmt::format(" (field {} '{}')", n.field, field);
  }
  return text;
}

}  // namespace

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

Session::Session(SessionConfig cfg) : cfg_(std::move(cfg)) {
  cfg_.validate();
  segment_ = cfg_.trajectory;
  const double n = std::ceil(segment_->duration() * 1000.0 / cfg_.period_ms - 1e-9);
  sample_count_ = static_cast<std::uint32_t>(n) + 1;
  track_.duration_s = segment_->duration();
}

const LinkStats& Session::link() const {
  link_.decoder = decoder_.stats();
  link_.unpack_errors = decoder_.unpack_errors();
  return link_;
}

std::vector<std::uint8_t> Session::take_output() {
  std::vector<std::uint8_t> out;
  out.swap(tx_);
  return out;
}

std::vector<SessionNote> Session::take_notes() {
  std::vector<SessionNote> out;
  out.swap(notes_);
  return out;
}

void Session::note(Micros now, SessionNote::Level level, std::string text) {
  notes_.push_back({now, level, std::move(text)});
}

std::uint16_t Session::send(const wire::Message& m, Micros now) {
  const std::uint16_t seq = tx_seq_++;
  link_.tx_bytes += wire::encode(m, seq, tx_);
  ++link_.tx_frames;
  last_tx_us_ = now;
  return seq;
}

void Session::send_acked(wire::Message m, Micros now) {
  PendingAck p;
  p.type = wire::type_of(m);
  p.seqs.push_back(send(m, now));
  p.tries = 1;
  p.last_try_us = now;
  p.next_try_us = now + cfg_.retry_interval_us;
  p.msg = std::move(m);
  pending_ = std::move(p);
}

void Session::start(Micros now) {
  if (phase_ != Phase::kIdle) return;
  begin_hello(now);
  note(now, SessionNote::Level::kInfo, "handshake: HELLO sent");
  schedule(now);
}

void Session::begin_hello(Micros now) {
  last_rx_us_ = now;
  phase_since_us_ = now;
  phase_ = Phase::kHello;
  tx_.push_back(0x00);  // flush any partial frame the robot's decoder holds
  ++link_.tx_bytes;
  wire::Hello hello;
  hello.session_id = cfg_.session_id;
  hello.tool_major = cfg_.tool_major;
  hello.tool_minor = cfg_.tool_minor;
  send_acked(hello, now);
}

void Session::on_bytes(std::span<const std::uint8_t> bytes, Micros now) {
  link_.rx_bytes += bytes.size();
  decoder_.feed(bytes, [&](const wire::Frame& f) { handle_frame(f, now); });
  on_timer(now);
}

void Session::handle_frame(const wire::Frame& f, Micros now) {
  ++link_.rx_frames;
  if (last_rx_seq_) {
    const auto gap = static_cast<std::uint16_t>(f.seq - *last_rx_seq_ - 1u);
    // A huge jump is a robot reset (sequence restarts), not 60000 lost frames.
    if (gap != 0 && gap < 1000) {
      link_.rx_seq_gaps += gap;
      rx_loss_ = 1.0 - (1.0 - rx_loss_) * std::pow(1.0 - kLossWeight, gap);
    }
  }
  rx_loss_ *= 1.0 - kLossWeight;
  last_rx_seq_ = f.seq;
  last_rx_us_ = now;
  if (on_frame_rx) on_frame_rx(f, now);
  if (phase_ == Phase::kDone || phase_ == Phase::kLinkLost) return;

  if (const auto* ack = std::get_if<wire::HelloAck>(&f.msg)) {
    if (phase_ != Phase::kHello || !pending_ || pending_->type != RL_MSG_HELLO) return;
    if (ack->session_id != cfg_.session_id) return;  // a stale reply from another session
    pending_.reset();
    hello_ack_ = *ack;
    track_.buffer_capacity = ack->setpoint_capacity;
    note(now, SessionNote::Level::kInfo,
         fmt::format("robot {:#010x} firmware {}.{}.{}, protocol v{}, buffer {} samples",
                     ack->robot_id, ack->fw_major, ack->fw_minor, ack->fw_patch, ack->version,
                     ack->setpoint_capacity));
    if (ack->version != RL_PROTOCOL_VERSION) {
      finish(now, Outcome::kRefused,
             fmt::format("robot chose protocol version {}, this tool speaks {}", ack->version,
                         RL_PROTOCOL_VERSION));
      return;
    }
    const bool h2 = cfg_.gains.controller == RL_CTRL_H2;
    if (!(ack->capabilities & (h2 ? RL_CAP_H2 : RL_CAP_KANAYAMA_PI))) {
      finish(now, Outcome::kRefused,
             fmt::format("robot firmware has no {} controller", h2 ? "H2" : "Kanayama+PI"));
      return;
    }
    if (ack->setpoint_capacity < 2) {
      finish(
          now, Outcome::kRefused,
          fmt::format("robot setpoint buffer of {} samples is too small", ack->setpoint_capacity));
      return;
    }
    if (resuming_ || (link_.link_losses > 0 && !cfg_.resume)) {
      // The robot's odometry restarts at this HELLO (PROTOCOL.md 7.7): its pose then, in the
      // old frame, is about the last pose telemetry showed before this HELLO_ACK (in order).
      resume_old_theta_ = track_.last ? track_.last->theta : 0.0;
      resume_old_pose_.reset();
      if (track_.last && track_.last_rx_us > last_traj_rx_us_) {
        const double L = cfg_.params.lookahead_m;
        const wire::Telemetry& t = *track_.last;
        resume_old_pose_ = Pose2{t.x + L * std::cos(t.theta), t.y + L * std::sin(t.theta), t.theta};
        resume_old_ahead_s_ = static_cast<double>(track_.last_rx_us - last_traj_rx_us_) / 1e6;
      }
      phase_ = Phase::kResync;
      phase_since_us_ = now;
      return;
    }
    phase_ = Phase::kParams;
    send_acked(wire::SetParams{cfg_.params}, now);
    return;
  }
  if (const auto* ack = std::get_if<wire::Ack>(&f.msg)) {
    handle_ack(ack->acked_seq, ack->acked_type, now);
    return;
  }
  if (const auto* nack = std::get_if<wire::Nack>(&f.msg)) {
    handle_nack(*nack, now);
    return;
  }
  if (const auto* t = std::get_if<wire::Telemetry>(&f.msg)) {
    handle_telemetry(*t, now);
    return;
  }
  if (const auto* e = std::get_if<wire::Event>(&f.msg)) {
    handle_event(*e, now);
    return;
  }
  if (const auto* pong = std::get_if<wire::Pong>(&f.msg)) {
    for (auto it = pings_.begin(); it != pings_.end(); ++it) {
      if (it->first != pong->id) continue;
      const Micros sent = it->second;
      // PROTOCOL.md 7.12: the robot's own time between receiving the PING and queueing the
      // PONG is not part of the round trip (modulo 2^32, like every robot time).
      const std::uint32_t turnaround_us = pong->robot_tx_us - pong->robot_rx_us;
      link_.rtt_ms.push_back(static_cast<double>(now - sent - static_cast<Micros>(turnaround_us)) /
                             1000.0);
      // NTP-style offset: robot midpoint minus ground midpoint, on the robot's 32-bit clock.
      const std::uint32_t robot_mid =
          pong->robot_rx_us + (pong->robot_tx_us - pong->robot_rx_us) / 2u;
      const auto ground_mid = static_cast<std::uint32_t>((sent + now) / 2);
      link_.clock_offset_ms =
          static_cast<double>(static_cast<std::int32_t>(robot_mid - ground_mid)) / 1000.0;
      pings_.erase(pings_.begin(), it + 1);
      break;
    }
  }
}

void Session::handle_ack(std::uint16_t seq, std::uint8_t type, Micros now) {
  if (!pending_ || pending_->type != type ||
      std::find(pending_->seqs.begin(), pending_->seqs.end(), seq) == pending_->seqs.end()) {
    return;  // a duplicate ACK of an earlier try, or of something no longer pending
  }
  pending_.reset();
  switch (type) {
    case RL_MSG_SET_PARAMS:
      note(now, SessionNote::Level::kInfo, "robot parameters acknowledged");
      phase_ = Phase::kGains;
      send_acked(wire::SetGains{cfg_.gains}, now);
      break;
    case RL_MSG_SET_GAINS: {
      note(now, SessionNote::Level::kInfo,
           fmt::format("gains acknowledged ({})",
                       cfg_.gains.controller == RL_CTRL_H2 ? "H2" : "Kanayama+PI"));
      begin_prefill(now);
      break;
    }
    case RL_MSG_START:
      note(now, SessionNote::Level::kInfo, "START acknowledged: running");
      phase_ = Phase::kRunning;
      phase_since_us_ = now;
      last_traj_time_s_ = -cfg_.start_delay_ms / 1000.0;
      last_traj_rx_us_ = now;
      break;
    case RL_MSG_STOP:
      note(now, SessionNote::Level::kInfo, "STOP acknowledged");
      phase_since_us_ = now;
      break;
    case RL_MSG_ESTOP:
      note(now, SessionNote::Level::kWarn, "ESTOP acknowledged: motors off");
      finish(now, stop_outcome_, stop_reason_);
      break;
    default:
      break;
  }
}

void Session::begin_prefill(Micros now) {
  if (cfg_.anchor_reference && segment_offset_s_ == 0.0) {
    if (!track_.last) {
      awaiting_anchor_ = true;  // the next telemetry brings the pose
      return;
    }
    awaiting_anchor_ = false;
    const wire::Telemetry& t = *track_.last;
    const double L = cfg_.params.lookahead_m;
    const Pose2 c{t.x + L * std::cos(t.theta), t.y + L * std::sin(t.theta), t.theta};
    segment_ = cfg_.anchor_reference(c);
    const double n = std::ceil(segment_->duration() * 1000.0 / cfg_.period_ms - 1e-9);
    sample_count_ = static_cast<std::uint32_t>(n) + 1;
    track_.duration_s = segment_->duration();
    note(now, SessionNote::Level::kInfo,
         fmt::format("reference anchored at the robot: x={:.4f} y={:.4f} theta={:.4f}", c.x, c.y,
                     c.theta));
  }
  // Pre-fill: the lead (bounded by the robot's buffer), confirmed by telemetry before START.
  phase_ = Phase::kPrefill;
  phase_since_us_ = now;
  sent_upto_ = 0;
  robot_next_ = 0;
  robot_window_ = track_.buffer_capacity;
  out_.clear();
  out_base_ = 0;
  send_order_ = 0;
  traj_done_ = false;
  top_up(now, true);
}

void Session::handle_nack(const wire::Nack& n, Micros now) {
  if (!pending_ || pending_->type != n.acked_type ||
      std::find(pending_->seqs.begin(), pending_->seqs.end(), n.acked_seq) ==
          pending_->seqs.end()) {
    return;
  }
  if (n.acked_type == RL_MSG_HELLO && n.reason == RL_NACK_BAD_STATE) {
    // The robot is still running an earlier trajectory; it stops it and we HELLO again on the
    // retry timer. This try does not count: the robot's stop is bounded (about 3 s), and so is
    // the patience for it (kHelloBadStateTries).
    if (++pending_->busy_tries <= kHelloBadStateTries) {
      note(now, SessionNote::Level::kWarn, "robot is stopping an earlier run; will HELLO again");
      pending_->tries = std::max(1, pending_->tries - 1);
      return;
    }
    pending_.reset();
    finish(now, Outcome::kRefused,
           fmt::format("robot still busy with an earlier run after {} HELLOs ({:.1f} s)",
                       kHelloBadStateTries,
                       static_cast<double>(kHelloBadStateTries * cfg_.retry_interval_us) / 1e6));
    return;
  }
  if (n.acked_type == RL_MSG_START && n.reason == RL_NACK_BAD_STATE && track_.last &&
      moving_state(track_.last->state)) {
    // A retried START whose first try arrived (its ACK was lost): the robot is already
    // armed or running our trajectory. That is the acknowledgement.
    handle_ack(n.acked_seq, n.acked_type, now);
    return;
  }
  pending_.reset();
  if (n.acked_type == RL_MSG_STOP && n.reason == RL_NACK_BAD_STATE) {
    // Nothing to stop: the robot is already at rest.
    finish(now, stop_outcome_, stop_reason_);
    return;
  }
  finish(now, Outcome::kRefused, nack_text(n));
}

void Session::handle_event(const wire::Event& e, Micros now) {
  track_.events.push_back(e);
  // A RESET before the HELLO_ACK is the robot booting (or the port opening resets it): news,
  // not a fault. Later it is one (below).
  const bool bad = e.code == RL_EV_WATCHDOG_STOP || e.code == RL_EV_UNDERRUN_STOP ||
                   e.code == RL_EV_PARAM_REFUSED || e.code == RL_EV_ESTOP ||
                   (e.code == RL_EV_RESET && phase_ != Phase::kHello);
  note(now, bad ? SessionNote::Level::kWarn : SessionNote::Level::kInfo,
       fmt::format("robot event: {} (arg {}, detail {}) at robot t={:.3f} s", rl_event_text(e.code),
                   e.arg, e.detail, e.robot_time_s));
  if (e.code == RL_EV_SETPOINT_GAP &&
      (phase_ == Phase::kPrefill || phase_ == Phase::kStart || phase_ == Phase::kRunning)) {
    // The robot stored a frame beyond a new hole that starts at sample n (detail: its low 16
    // bits): the frame that carried n was lost. Resend what went with n in that frame at once,
    // rather than waiting for telemetry to show it (other lost frames show in telemetry).
    const auto delta =
        static_cast<std::int16_t>(static_cast<std::uint16_t>(e.detail - (robot_next_ & 0xFFFFu)));
    const auto n = static_cast<std::uint32_t>(static_cast<std::int64_t>(robot_next_) + delta);
    const SampleTx* r = n >= robot_next_ ? sample_tx(n) : nullptr;
    // A gap reported less than a round trip after n was sent again may predate that resend.
    const double rtt_ms = link_.rtt_ms.empty() ? 0.0 : link_.rtt_ms.back();
    if (r && !r->held && r->sends > 0 && static_cast<double>(now - r->last_us) >= rtt_ms * 1000.0) {
      std::vector<std::uint32_t> run;
      const std::uint32_t order = r->last_order;
      for (std::uint32_t k = n; k < sent_upto_; ++k) {
        const SampleTx* q = sample_tx(k);
        if (!q || q->held || q->last_order != order) break;
        run.push_back(k);
      }
      resend(run, now, "gap", true);
    }
  }
  if (e.code == RL_EV_RESET && phase_ != Phase::kHello) {
    // The robot rebooted under us: whatever it had is gone.
    finish(now, Outcome::kFaulted, "robot reset during the run");
  }
}

void Session::handle_telemetry(const wire::Telemetry& t, Micros now) {
  ++track_.telemetry;
  track_.last = t;
  track_.last_rx_us = now;
  robot_next_ = t.next_index;
  blind_noted_ = false;
  // Samples below next_index are done with; those the held mask shows need no resend.
  forget_before(robot_next_);
  for (std::uint32_t i = 0; i < 32; ++i) {
    if ((t.held_mask >> i) & 1u) {
      if (SampleTx* r = sample_tx(t.next_index + 1 + i)) r->held = true;
    }
  }
  robot_window_ = t.next_index + t.free_slots;
  if (track_.buffer_capacity >= t.free_slots)
    track_.buffer_fill = track_.buffer_capacity - t.free_slots;
  track_.err_robot_m = std::hypot(t.err_x, t.err_y);
  // TRAJ_DONE is latched until the next START (PROTOCOL.md 7.14): before our START is
  // acknowledged it is the previous run's. (Honoured in any phase, a second session on the same
  // robot stopped its run a lead before the end and called it completed.)
  if ((t.flags & RL_TF_TRAJ_DONE) && phase_ == Phase::kRunning && t.state == RL_ST_RUNNING)
    traj_done_ = true;

  const bool tracking = t.state == RL_ST_RUNNING || t.state == RL_ST_STOPPING;
  if (moving_state(t.state)) {
    last_traj_time_s_ = t.traj_time_s;
    last_traj_rx_us_ = now;
    track_.traj_time_s = t.traj_time_s;
    track_.progress_s = segment_offset_s_ + std::max(0.0, t.traj_time_s);
  }
  if (tracking && t.traj_time_s >= 0.0 &&
      (phase_ == Phase::kRunning || phase_ == Phase::kStopping)) {
    const double L = cfg_.params.lookahead_m;
    const RefSample ref = segment_->sample(std::min(t.traj_time_s, segment_->duration()));
    const double cx = t.x + L * std::cos(t.theta), cy = t.y + L * std::sin(t.theta);
    track_.err_ground_m = std::hypot(cx - ref.p.x(), cy - ref.p.y());
    track_.ground_all.add(track_.err_ground_m);
    if (track_.progress_s >= cfg_.settle_s) {
      track_.ground_after_settle.add(track_.err_ground_m);
      track_.robot_after_settle.add(track_.err_robot_m);
    }
    if (t.state == RL_ST_RUNNING) {
      ++track_.running_telemetry;
      if (t.flags & RL_TF_SATURATED) ++track_.saturated;
    }
  }

  if (awaiting_anchor_ && phase_ == Phase::kGains) {
    begin_prefill(now);
    return;
  }
  switch (phase_) {
    case Phase::kResync: {
      if (moving_state(t.state)) {
        if (!pending_ && t.state != RL_ST_STOPPING)
          send_acked(wire::Stop{cfg_.stop_decel_mps2}, now);
        return;
      }
      if (!cfg_.resume) {
        finish(now, Outcome::kLinkLost,
               "link was lost; the robot is stopped (use --resume to continue)");
        return;
      }
      // Re-anchor the rest of the reference at the robot's pose and continue from there.
      const double L = cfg_.params.lookahead_m;
      const Pose2 pose{t.x + L * std::cos(t.theta), t.y + L * std::sin(t.theta), t.theta};
      double t_resume = std::clamp(last_traj_time_s_, 0.0, segment_->duration());
      if (resume_old_pose_) {
        // The robot went on (and then stopped along the path) after the last trajectory time
        // the session saw: resume at the reference point nearest to where it came to rest.
        // Its trajectory time cannot have run faster than real time since then.
        const double end = std::min(segment_->duration(), t_resume + resume_old_ahead_s_);
        const Eigen::Vector2d at(resume_old_pose_->x, resume_old_pose_->y);
        double best = (segment_->sample(t_resume).p - at).norm();
        for (double t = t_resume + 0.01; t <= end; t += 0.01) {
          const double d = (segment_->sample(t).p - at).norm();
          if (d < best) {
            best = d;
            t_resume = t;
          }
        }
      } else if (last_traj_rx_us_ <= lost_at_us_) {
        // No news at all from the robot since before the loss (a downlink outage, say). It went
        // on tracking until its watchdog (watchdog_ms after the last frame the session sent) or
        // the first new HELLO stopped it, whichever came first, and then slowed down along the
        // path at 1 m/s^2 (PROTOCOL.md 8.7): from speed v that adds v / 2 of trajectory time
        // per m/s^2 -- unless it ran out of samples first (the credit seen last bounds what was
        // sent), where an underrun holds the last one. Its heading turned with the path
        // meanwhile. (Taking the last trajectory time seen, the robot drove the stretch again,
        // shifted: 12 cm off after a 1.5 s downlink outage.)
        const double half_rtt_us = link_.rtt_ms.empty() ? 0.0 : link_.rtt_ms.back() * 500.0;
        const Micros stop_at =
            std::min(lost_last_tx_us_ + Micros{cfg_.params.watchdog_ms} * 1000, reopened_us_) +
            static_cast<Micros>(half_rtt_us);
        const double t_seen = t_resume;
        double t =
            t_seen + std::max<double>(0.0, static_cast<double>(stop_at - last_traj_rx_us_) / 1e6);
        t = std::min(t, segment_->duration());
        t += segment_->sample(t).speed / (2.0 * kFailsafeDecelMps2);
        const double last_held =
            sent_upto_ > 0 ? (sent_upto_ - 1) * (cfg_.period_ms / 1000.0) : 0.0;
        t_resume = std::clamp(std::min(t, last_held), t_seen, segment_->duration());
        resume_old_theta_ += std::remainder(
            segment_->sample(t_resume).psi - segment_->sample(t_seen).psi, 2.0 * M_PI);
      }
      // The rest of the reference is in the old odometry frame; the new one (origin at the
      // robot's pose at the HELLO) is turned by the robot's heading then. Rotate the rest into
      // it; make_resumed translates it onto the robot. (Translated only, the rest of a circle
      // resumed half way round was driven turned by pi, ending 1-2 m from where it should.)
      std::shared_ptr<const Trajectory> rest = segment_;
      if (resume_old_theta_ != 0.0)
        rest = make_rotated(segment_, -resume_old_theta_);
      segment_ = make_resumed(rest, t_resume, cfg_.resume_ramp_s, pose);
      segment_offset_s_ += t_resume;
      const double n = std::ceil(segment_->duration() * 1000.0 / cfg_.period_ms - 1e-9);
      sample_count_ = static_cast<std::uint32_t>(n) + 1;
      track_.duration_s = segment_offset_s_ + segment_->duration();
      resuming_ = false;
      note(now, SessionNote::Level::kWarn,
           fmt::format(
               "resuming at t={:.2f} s, reference re-anchored at x={:.3f} y={:.3f} theta={:.3f}",
               segment_offset_s_, pose.x, pose.y, pose.theta));
      phase_ = Phase::kParams;
      send_acked(wire::SetParams{cfg_.params}, now);
      return;
    }
    case Phase::kPrefill: {
      const std::uint32_t want = std::min<std::uint32_t>(sent_upto_, sample_count_);
      if (t.next_index >= want && want >= 2) {
        phase_ = Phase::kStart;
        send_acked(wire::Start{cfg_.start_delay_ms}, now);
      } else {
        resend_lost(now);
        top_up(now, false);
      }
      return;
    }
    case Phase::kStart:
    case Phase::kRunning: {
      if (phase_ == Phase::kRunning &&
          (t.state == RL_ST_STOPPING || t.state == RL_ST_STOPPED || t.state == RL_ST_ESTOP) &&
          !pending_) {
        std::string why = "robot stopped by itself";
        if (t.flags & RL_TF_UNDERRUN) why = "robot stopped: setpoint buffer underrun";
        if (t.flags & RL_TF_WATCHDOG) why = "robot stopped: link watchdog expired";
        if (t.state == RL_ST_ESTOP) why = "robot is in emergency stop";
        note(now, SessionNote::Level::kError, why);
        stop_outcome_ = Outcome::kFaulted;
        stop_reason_ = why;
        phase_ = Phase::kStopping;
        phase_since_us_ = now;
        if (t.state != RL_ST_STOPPING) finish(now, Outcome::kFaulted, why);
        return;
      }
      // Streamed while START's ACK is awaited too: a START whose ACK was lost has the robot running
      // on the prefill for a retry interval or more.
      resend_lost(now);
      top_up(now, false);
      if (phase_ == Phase::kRunning) {
        if (traj_done_ && sent_upto_ >= sample_count_) {
          note(now, SessionNote::Level::kInfo, "trajectory done: stopping");
          enter_stopping(now, Outcome::kCompleted, "trajectory completed");
        }
      }
      return;
    }
    case Phase::kStopping:
      // STOPPED, or at rest once the STOP was acknowledged (a robot that never started
      // ACKs a STOP and stays READY).
      if (t.state == RL_ST_STOPPED || (estop_sent_ && t.state == RL_ST_ESTOP) ||
          (at_rest_state(t.state) && (!pending_ || stop_outcome_ == Outcome::kFaulted))) {
        finish(now, stop_outcome_, stop_reason_);
      }
      return;
    default:
      return;
  }
}

wire::Setpoint Session::sample_at(std::uint32_t index) const {
  const double t = std::min(index * (cfg_.period_ms / 1000.0), segment_->duration());
  const RefSample r = segment_->sample(t);
  return wire::Setpoint{r.p.x(), r.p.y(), r.v.x(), r.v.y(), r.a.x(), r.a.y()};
}

Session::SampleTx* Session::sample_tx(std::uint32_t index) {
  if (index < out_base_ || index - out_base_ >= out_.size()) return nullptr;
  return &out_[index - out_base_];
}

const Session::SampleTx* Session::sample_tx(std::uint32_t index) const {
  return const_cast<Session*>(this)->sample_tx(index);
}

void Session::forget_before(std::uint32_t index) {
  while (!out_.empty() && out_base_ < index) {
    out_.pop_front();
    ++out_base_;
  }
  if (out_.empty()) out_base_ = std::max(out_base_, std::min(index, sent_upto_));
}

double Session::byte_loss() const {
  // The robot's frames lost on the way (sequence gaps, a moving average over ~50 frames), turned
  // into a fraction of bytes at their mean length. The downlink's losses stand for the uplink's:
  // a Bluetooth link fades both ways.
  if (rx_loss_ < 1e-3 || link_.rx_frames == 0) return 0.0;
  const double frames = static_cast<double>(link_.rx_frames + link_.rx_seq_gaps);
  const double mean_len = std::max(8.0, static_cast<double>(link_.rx_bytes) / frames);
  return 1.0 - std::pow(1.0 - std::min(rx_loss_, 0.99), 1.0 / mean_len);
}

unsigned Session::frame_samples() const {
  // A frame of n samples is 16 n + 16 bytes on the wire and arrives whole with (1 - e)^(16 n + 16)
  // on a link losing a fraction e of its bytes, so a delivered sample costs
  // (16 n + 16) / (n (1 - e)^(16 n + 16)) bytes: least at the default 5 down to e ~ 0.2 %, at 2
  // for e = 1 % (39 bytes a sample instead of 50 with 5).
  const unsigned most = std::clamp<unsigned>(cfg_.samples_per_frame, 1u, RL_SETPOINTS_MAX);
  const double e = byte_loss();
  if (e <= 0.0) return most;
  unsigned best = most;
  double best_cost = std::numeric_limits<double>::infinity();
  for (unsigned n = most; n >= 1; --n) {
    const double bytes = setpoints_frame_bytes(n);
    const double cost = bytes / (n * std::pow(1.0 - e, bytes));
    if (cost < best_cost) {
      best_cost = cost;
      best = n;
    }
  }
  return best;
}

void Session::send_samples(std::uint32_t from, std::uint32_t to, Micros now, int copies) {
  const unsigned per_frame = frame_samples();
  while (from < to) {
    wire::Setpoints sp;
    sp.first_index = from;
    sp.period_ms = cfg_.period_ms;
    const std::uint32_t end = std::min<std::uint32_t>(to, from + per_frame);
    for (std::uint32_t k = from; k < end; ++k) sp.samples.push_back(sample_at(k));
    sp.end = end == sample_count_;
    const std::uint32_t first_order = send_order_ + 1;
    for (int c = 0; c < copies; ++c) {
      send(sp, now);
      ++send_order_;
    }
    if (out_.empty() && from > out_base_) out_base_ = from;
    for (std::uint32_t k = std::max(from, out_base_); k < end; ++k) {
      while (k - out_base_ >= out_.size()) out_.push_back(SampleTx{});
      SampleTx& r = out_[k - out_base_];
      if (r.sends == 0) r.first_order = first_order;
      r.last_order = send_order_;
      r.last_us = now;
      r.sends = static_cast<std::uint16_t>(std::min<int>(r.sends + copies, 0xFFFF));
    }
    link_.samples_sent +=
        static_cast<std::uint64_t>(end - from) * static_cast<std::uint64_t>(copies);
    from = end;
  }
}

void Session::resend(const std::vector<std::uint32_t>& indices, Micros now, const char* why,
                     bool say) {
  if (indices.empty()) return;
  // Runs of consecutive indices go out together.
  for (std::size_t i = 0; i < indices.size();) {
    std::size_t j = i + 1;
    while (j < indices.size() && indices[j] == indices[j - 1] + 1) ++j;
    const int copies = send_copies(indices[i], now);
    send_samples(indices[i], indices[j - 1] + 1, now, copies);
    link_.samples_resent += static_cast<std::uint64_t>(j - i) * static_cast<std::uint64_t>(copies);
    i = j;
  }
  if (say) {
    note(now, SessionNote::Level::kInfo,
         fmt::format("setpoints {}..{} ({} samples) not received ({}): resending", indices.front(),
                     indices.back(), indices.size(), why));
  }
}

double Session::traj_time_estimate(Micros now) const {
  // The robot's trajectory time now: the last reported one, advanced at real time since.
  return last_traj_time_s_ + static_cast<double>(now - last_traj_rx_us_) / 1e6;
}

bool Session::robot_moving() const {
  return phase_ == Phase::kRunning ||
         (phase_ == Phase::kStart && track_.last && moving_state(track_.last->state));
}

double Session::slack_s(std::uint32_t index, Micros now) const {
  // Time left to get sample `index` to a moving robot: it first needs it when its trajectory time
  // reaches index - 1 periods (it interpolates between index - 1 and index), and a frame takes
  // about half a round trip to get there.
  if (!robot_moving()) return std::numeric_limits<double>::infinity();
  const double t_est = traj_time_estimate(now);
  const double half_rtt_s = link_.rtt_ms.empty() ? 0.0 : link_.rtt_ms.back() / 2000.0;
  return (static_cast<double>(index) - 1.0) * (cfg_.period_ms / 1000.0) - t_est - half_rtt_s;
}

int Session::send_copies(std::uint32_t index, Micros now) const {
  // How many times to send a frame holding sample `index`, so that the robot misses it with a
  // chance of at most kMissTarget: a frame is lost with p = 1 - (1 - e)^bytes, and there are
  // r = slack / setpoint timeout rounds left to find out and send again before the robot needs
  // the sample (slack_s). The copies still wanted,
  // N = log(kMissTarget) / log(p) less those already sent and lost, are spread over the rounds
  // in proportion 1 : 2 : ... : r, this one first: few copies while feedback can still ask for
  // more, many when there is no time left. A clean link (p = 0), or a robot not moving yet, gets
  // one copy.
  if (!robot_moving()) return 1;
  const double e = byte_loss();
  if (e <= 0.0) return 1;
  const double bytes = setpoints_frame_bytes(frame_samples());
  const double p = 1.0 - std::pow(1.0 - e, bytes);
  if (p < 1e-6) return 1;
  const double rto_s = static_cast<double>(setpoint_timeout()) / 1e6;
  const double rounds = std::clamp(std::floor(slack_s(index, now) / rto_s), 1.0, 10.0);
  const SampleTx* r = sample_tx(index);
  const double lost = r ? r->sends : 0.0;
  const double need = std::max(1.0, std::log(kMissTarget) / std::log(p) - lost);
  return static_cast<int>(
      std::clamp(std::ceil(2.0 * need / (rounds * (rounds + 1.0))), 1.0, double{kMaxCopies}));
}

Micros Session::setpoint_timeout() const {
  // A sample sent at ts reaches the robot about half a round trip later, shows up in the next
  // telemetry (one telemetry period at most), which takes the other half back. The worst of the
  // last four round trips covers jitter; one more period and 20 ms cover the wire time of a
  // burst of frames. Too short only costs a needless resend (the robot ignores what it holds).
  double rtt_ms = 0;
  const std::size_t n = link_.rtt_ms.size();
  for (std::size_t i = n > 4 ? n - 4 : 0; i < n; ++i) rtt_ms = std::max(rtt_ms, link_.rtt_ms[i]);
  const double period_ms = std::max<double>(cfg_.params.telemetry_period_ms, 1.0);
  return static_cast<Micros>((rtt_ms + 2.0 * period_ms + 20.0) * 1000.0);
}

void Session::resend_lost(Micros now) {
  // Selective repeat (PROTOCOL.md 8.5), on each telemetry (now = its arrival). A sample the
  // robot does not hold was lost when
  //  - a sample first sent after its last send is held: that later frame arrived, and the byte
  //    stream keeps its order, so the earlier frame was lost (known at once, no timeout);
  //  - or its last send is a setpoint timeout old: telemetry would have shown it by now;
  //  - or, with less than two timeouts left before the robot needs it, half a timeout old:
  //    a needless resend costs bandwidth, a late one the run.
  std::uint32_t arrived = 0;  // the latest send order known to have arrived
  for (std::uint32_t k = robot_next_; k < sent_upto_; ++k) {
    const SampleTx* r = sample_tx(k);
    if (r && r->held) arrived = std::max(arrived, r->first_order);
  }
  const Micros rto = setpoint_timeout();
  std::vector<std::uint32_t> lost;
  for (std::uint32_t k = robot_next_; k < sent_upto_; ++k) {
    const SampleTx* r = sample_tx(k);
    if (!r || r->held || r->sends == 0) continue;
    const Micros age = now - r->last_us;
    const bool urgent = slack_s(k, now) < 2.0 * static_cast<double>(rto) / 1e6;
    if (r->last_order < arrived || age >= rto || (urgent && 2 * age >= rto)) lost.push_back(k);
  }
  resend(lost, now, "telemetry", true);
}

void Session::resend_blind(Micros now) {
  // No telemetry for a setpoint timeout: resend blindly, every timeout, what the robot was not
  // known to hold. An uplink outage often comes with a downlink one, and the robot ignores what
  // it holds, so the cost is bandwidth (at most the credit window, 32 samples or ~600 bytes, per
  // timeout) and only until the link timeout. Said once per silence: repeated every timeout, it
  // would flood the status display.
  const Micros rto = setpoint_timeout();
  std::vector<std::uint32_t> due;
  for (std::uint32_t k = robot_next_; k < sent_upto_; ++k) {
    const SampleTx* r = sample_tx(k);
    if (r && !r->held && r->sends > 0 && now - r->last_us >= rto) due.push_back(k);
  }
  if (due.empty()) return;
  resend(due, now, "no telemetry", !blind_noted_);
  blind_noted_ = true;
}

void Session::top_up(Micros now, bool force) {
  if (robot_next_ < sent_upto_ && now - track_.last_rx_us >= setpoint_timeout()) resend_blind(now);
  const double period_s = cfg_.period_ms / 1000.0;
  double horizon_s;  // trajectory time up to which the robot should hold samples
  if (!robot_moving()) {
    horizon_s = cfg_.lead_s;
  } else {
    const double t_est = traj_time_estimate(now);
    horizon_s = std::max(t_est, 0.0) + cfg_.lead_s;
  }
  auto want =
      static_cast<std::uint32_t>(std::clamp(std::floor(horizon_s / period_s) + 2.0, 0.0, 4.0e9));
  want = std::min({want, sample_count_, robot_window_});
  if (want <= sent_upto_) return;
  if (force || want - sent_upto_ >= frame_samples() || now >= next_topup_us_ ||
      want == sample_count_) {
    send_samples(sent_upto_, want, now, send_copies(sent_upto_, now));
    sent_upto_ = want;
    next_topup_us_ = now + cfg_.send_interval_us;
  }
}

void Session::enter_stopping(Micros now, Outcome outcome, std::string why) {
  stop_outcome_ = outcome;
  stop_reason_ = std::move(why);
  phase_ = Phase::kStopping;
  phase_since_us_ = now;
  send_acked(wire::Stop{cfg_.stop_decel_mps2}, now);
}

void Session::finish(Micros now, Outcome outcome, std::string why) {
  if (phase_ == Phase::kDone) return;
  phase_ = Phase::kDone;
  outcome_ = outcome;
  outcome_text_ = std::move(why);
  pending_.reset();
  note(now, outcome == Outcome::kCompleted ? SessionNote::Level::kInfo : SessionNote::Level::kError,
       fmt::format("session {}: {}", outcome_name(outcome), outcome_text_));
  wakeup_ = kNever;
}

void Session::request_stop(Micros now) {
  switch (phase_) {
    case Phase::kDone:
      return;
    case Phase::kStart:
    case Phase::kRunning:
      note(now, SessionNote::Level::kWarn, "interrupted: sending STOP (interrupt again for ESTOP)");
      enter_stopping(now, Outcome::kInterrupted, "interrupted by the user");
      break;
    case Phase::kStopping:
      request_estop(now);
      return;
    default:
      // Nothing is moving yet: stop right here.
      finish(now, Outcome::kInterrupted, "interrupted by the user before the robot moved");
      return;
  }
  schedule(now);
}

void Session::request_estop(Micros now) {
  if (phase_ == Phase::kDone) return;
  if (stop_outcome_ == Outcome::kCompleted || phase_ != Phase::kStopping) {
    stop_outcome_ = Outcome::kInterrupted;
    stop_reason_ = "interrupted by the user (ESTOP)";
  }
  note(now, SessionNote::Level::kError, "ESTOP: motors off");
  phase_ = Phase::kStopping;
  phase_since_us_ = now;
  estop_sent_ = true;
  send_acked(wire::Estop{}, now);
  schedule(now);
}

void Session::link_reopened(Micros now) {
  if (phase_ != Phase::kLinkLost) return;
  note(now, SessionNote::Level::kWarn, "link reopened: handshake again");
  reopened_us_ = now;
  last_rx_seq_.reset();
  resuming_ = cfg_.resume;
  begin_hello(now);
  schedule(now);
}

void Session::link_failed(Micros now, const std::string& why) {
  if (phase_ == Phase::kDone || phase_ == Phase::kLinkLost || phase_ == Phase::kIdle) return;
  ++link_.link_losses;
  pending_.reset();
  lost_at_us_ = now;
  lost_last_tx_us_ = last_tx_us_;
  phase_ = Phase::kLinkLost;
  phase_since_us_ = now;
  note(now, SessionNote::Level::kError, "link lost: " + why);
  wakeup_ = kNever;
}

void Session::link_abandoned(Micros now) {
  finish(now, Outcome::kLinkLost, "link lost and could not be reopened");
}

void Session::retry_pending(Micros now) {
  if (!pending_ || now < pending_->next_try_us) return;
  const int max_tries = pending_->type == RL_MSG_HELLO ? cfg_.hello_tries : cfg_.ack_tries;
  // A HELLO try during which a valid frame came from the robot does not count (up to
  // hello_tries more): the robot is there, and on a lossy link its HELLO_ACK was lost.
  const bool heard = pending_->type == RL_MSG_HELLO && last_rx_us_ > pending_->last_try_us &&
                     pending_->heard_tries < cfg_.hello_tries;
  if (heard) ++pending_->heard_tries;
  if (heard || pending_->tries < max_tries) {
    if (!heard) ++pending_->tries;
    ++link_.retries;
    note(now, SessionNote::Level::kWarn,
         heard ? fmt::format("no reply to {} (the robot is heard): trying again",
                             rl_type_name(pending_->type))
               : fmt::format("no reply to {}: try {}/{}", rl_type_name(pending_->type),
                             pending_->tries, max_tries));
    pending_->seqs.push_back(send(pending_->msg, now));
    pending_->last_try_us = now;
    pending_->next_try_us = now + cfg_.retry_interval_us;
    return;
  }
  const std::uint8_t type = pending_->type;
  const int heard_tries = pending_->heard_tries;
  const int all_tries = max_tries + heard_tries;
  const double waited_s = static_cast<double>(all_tries * cfg_.retry_interval_us) / 1e6;
  pending_.reset();
  if (type == RL_MSG_HELLO && heard_tries > 0) {
    finish(
        now, Outcome::kLinkLost,
        fmt::format(
            "no HELLO_ACK from the robot after {} tries ({:.1f} s), though frames from it arrive: "
            "a link losing most frames, or firmware that does not speak this protocol?",
            all_tries, waited_s));
  } else if (type == RL_MSG_HELLO) {
    finish(now, Outcome::kLinkLost,
           fmt::format("no HELLO_ACK from the robot after {} tries ({:.1f} s): is it powered and "
                       "is this its port?",
                       all_tries, waited_s));
  } else if (type == RL_MSG_STOP) {
    note(now, SessionNote::Level::kError, "STOP not acknowledged: sending ESTOP");
    estop_sent_ = true;
    send_acked(wire::Estop{}, now);
  } else if (type == RL_MSG_ESTOP) {
    finish(now, stop_outcome_ == Outcome::kCompleted ? Outcome::kLinkLost : stop_outcome_,
           "ESTOP not acknowledged by the robot");
  } else {
    finish(now, Outcome::kLinkLost,
           fmt::format("no ACK for {} after {} tries ({:.1f} s)", rl_type_name(type), max_tries,
                       waited_s));
  }
}

void Session::on_timer(Micros now) {
  if (phase_ == Phase::kIdle || phase_ == Phase::kDone) return;
  if (phase_ != Phase::kLinkLost) {
    retry_pending(now);
    if (phase_ == Phase::kDone) return;
    if (phase_ != Phase::kHello && now - last_rx_us_ >= cfg_.link_timeout_us) {
      link_failed(now, fmt::format("no frames from the robot for {:.1f} s",
                                   static_cast<double>(now - last_rx_us_) / 1e6));
      return;
    }
    if (phase_ == Phase::kRunning || phase_ == Phase::kPrefill || phase_ == Phase::kStart)
      top_up(now, false);
    if (phase_ == Phase::kRunning && !traj_done_ &&
        traj_time_estimate(now) >
            segment_->duration() + static_cast<double>(cfg_.done_timeout_us) / 1e6) {
      enter_stopping(now, Outcome::kFaulted, "robot did not report the end of the trajectory");
    }
    if (phase_ == Phase::kStopping && !pending_ && now - phase_since_us_ >= cfg_.stop_timeout_us) {
      if (!estop_sent_) {
        note(now, SessionNote::Level::kError, "robot did not stop in time: sending ESTOP");
        stop_outcome_ =
            stop_outcome_ == Outcome::kInterrupted ? Outcome::kInterrupted : Outcome::kFaulted;
        stop_reason_ = "robot did not report STOPPED in time; ESTOP sent";
        estop_sent_ = true;
        send_acked(wire::Estop{}, now);
      } else {
        finish(now, stop_outcome_, stop_reason_);
        return;
      }
    }
    if (hello_ack_ && phase_ != Phase::kHello && now >= next_ping_us_) {
      wire::Ping ping;
      ping.id = ++ping_id_;
      ping.ground_time_us = static_cast<std::uint32_t>(now);
      pings_.emplace_back(ping.id, now);
      while (pings_.size() > 8) pings_.pop_front();
      send(ping, now);
      next_ping_us_ = now + cfg_.ping_interval_us;
    }
    if (hello_ack_ && now - last_tx_us_ >= cfg_.heartbeat_idle_us) {
      send(wire::Heartbeat{static_cast<std::uint32_t>(now / 1000)}, now);
    }
  }
  schedule(now);
}

void Session::schedule(Micros now) {
  if (phase_ == Phase::kDone || phase_ == Phase::kLinkLost) {
    wakeup_ = kNever;
    return;
  }
  Micros w = now + cfg_.heartbeat_idle_us;
  if (hello_ack_) w = std::min(w, last_tx_us_ + cfg_.heartbeat_idle_us);
  if (pending_) w = std::min(w, pending_->next_try_us);
  if (phase_ != Phase::kHello) w = std::min(w, last_rx_us_ + cfg_.link_timeout_us);
  if (hello_ack_ && phase_ != Phase::kHello) w = std::min(w, next_ping_us_);
  const bool streaming =
      phase_ == Phase::kRunning || phase_ == Phase::kPrefill || phase_ == Phase::kStart;
  if (streaming && sent_upto_ < sample_count_) {
    // The horizon advances one sample per period, so nothing new is due sooner than that.
    w = std::min(w, std::max(next_topup_us_, now + Micros{cfg_.period_ms} * 1000));
  }
  if (streaming && robot_next_ < sent_upto_) {
    // A blind resend (top_up) is due a timeout after both a sample's last send and the last
    // telemetry.
    Micros oldest = kNever;
    for (std::uint32_t k = robot_next_; k < sent_upto_; ++k) {
      const SampleTx* r = sample_tx(k);
      if (r && !r->held && r->sends > 0) oldest = std::min(oldest, r->last_us);
    }
    if (oldest != kNever) w = std::min(w, std::max(oldest, track_.last_rx_us) + setpoint_timeout());
  }
  if (phase_ == Phase::kStopping) w = std::min(w, phase_since_us_ + cfg_.stop_timeout_us);
  wakeup_ = std::max(w, now + 1);
}

}  // namespace ground
