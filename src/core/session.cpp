// The session: its phases and the dispatch of what arrives (frames, timers, calls) to them. The
// parts it is made of are in include/ground/session/: the setpoint stream, the acknowledged-
// request tracker, resume planning and the timer table.
#include "ground/session.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/core.h>

namespace ground {
namespace {

using detail::kNever;
using detail::Timer;

bool moving_state(std::uint8_t s) {
  return s == RL_ST_ARMED || s == RL_ST_RUNNING || s == RL_ST_STOPPING;
}

}  // namespace

// ---- phases ----------------------------------------------------------------------------------

void Session::start(Micros now) {
  if (phase_ != Phase::kIdle) return;
  begin_hello(now);
  note(now, SessionNote::Level::kInfo, "handshake: HELLO sent");
  schedule(now);
}

void Session::begin_hello(Micros now) {
  last_rx_us_ = now;
  timers_.set(Timer::kLinkTimeout, now + cfg_.link_timeout_us);
  phase_ = Phase::kHello;
  // Nothing is agreed on this link until its HELLO is acknowledged (no HEARTBEAT or PING
  // before: they would feed the watchdog of a robot that has not accepted this session).
  hello_acked_ = false;
  run_first_seq_ = tx_seq_;
  tx_.push_back(0x00);  // flush any partial frame the robot's decoder holds
  link_.on_tx(1, false);
  wire::Hello hello;
  hello.session_id = cfg_.session_id;
  hello.tool_major = cfg_.tool_major;
  hello.tool_minor = cfg_.tool_minor;
  send_acked(hello, now);
}

void Session::begin_prefill(Micros now) {
  if (cfg_.anchor_reference && segment_offset_s_ == 0.0) {
    if (!track_.last) {
      awaiting_anchor_ = true;  // the next telemetry brings the pose
      return;
    }
    awaiting_anchor_ = false;
    const Pose2 c = detail::controlled_pose(*track_.last, cfg_.params.lookahead_m);
    stream_.set_reference(cfg_.anchor_reference(c));
    track_.duration_s = stream_.reference()->duration();
    note(now, SessionNote::Level::kInfo,
         fmt::format("reference anchored at the robot: x={:.4f} y={:.4f} theta={:.4f}", c.x, c.y,
                     c.theta));
  }
  // Pre-fill: the lead (bounded by the robot's buffer), confirmed by telemetry before START.
  phase_ = Phase::kPrefill;
  stream_.restart(track_.buffer_capacity);
  traj_done_ = false;
  timers_.set(Timer::kPhaseDeadline, std::max(now, align_until_us_) + cfg_.phase_timeout_us);
  if (align_until_us_ > now)
    note(now, SessionNote::Level::kInfo,
         fmt::format("START held {:.1f} s for the robot's INS alignment at rest (--align)",
                     static_cast<double>(align_until_us_ - now) / 1e6));
  top_up(now, true);
}

void Session::link_reopened(Micros now) {
  if (phase_ != Phase::kLinkLost) return;
  note(now, SessionNote::Level::kWarn, "link reopened: handshake again");
  reopened_us_ = now;
  link_.forget_rx_seq();
  resuming_ = cfg_.resume;
  begin_hello(now);
  schedule(now);
}

void Session::link_failed(Micros now, const std::string& why) {
  if (phase_ == Phase::kDone || phase_ == Phase::kLinkLost || phase_ == Phase::kIdle) return;
  if (phase_ == Phase::kStopping && stop_outcome_ == Outcome::kInterrupted) {
    // The user asked to stop and the link died on the way: no reopening, no new HELLO; the
    // robot's watchdog stops it.
    finish(now, Outcome::kInterrupted,
           "interrupted by the user; link lost (" + why +
               ") before the robot confirmed the stop: "
               "its watchdog stops it");
    return;
  }
  ++link_.stats().link_losses;
  if (outage_since_us_ < 0) outage_since_us_ = now;
  requests_.clear();
  lost_at_us_ = now;
  lost_last_tx_us_ = last_tx_us_;
  phase_ = Phase::kLinkLost;
  note(now, SessionNote::Level::kError, "link lost: " + why);
  wakeup_ = kNever;
}

void Session::link_abandoned(Micros now) {
  finish(now, Outcome::kLinkLost, "link lost and could not be reopened");
}

// ---- what arrives ----------------------------------------------------------------------------

void Session::on_bytes(std::span<const std::uint8_t> bytes, Micros now) {
  link_.on_rx_bytes(bytes.size());
  decoder_.feed(bytes, [&](const wire::Frame& f) { handle_frame(f, now); });
  on_timer(now);
}

void Session::handle_frame(const wire::Frame& f, Micros now) {
  link_.on_rx_frame(f.seq);
  last_rx_us_ = now;
  timers_.set(Timer::kLinkTimeout, now + cfg_.link_timeout_us);
  if (on_frame_rx) on_frame_rx(f, now);
  if (phase_ == Phase::kDone || phase_ == Phase::kLinkLost) return;

  if (const auto* ack = std::get_if<wire::HelloAck>(&f.msg)) {
    handle_hello_ack(*ack, now);
  } else if (const auto* ack = std::get_if<wire::Ack>(&f.msg)) {
    handle_ack(ack->acked_seq, ack->acked_type, now);
  } else if (const auto* nack = std::get_if<wire::Nack>(&f.msg)) {
    handle_nack(*nack, now);
  } else if (const auto* t = std::get_if<wire::Telemetry>(&f.msg)) {
    handle_telemetry(*t, now);
  } else if (const auto* e = std::get_if<wire::Event>(&f.msg)) {
    handle_event(*e, now);
  } else if (const auto* pong = std::get_if<wire::Pong>(&f.msg)) {
    link_.on_pong(*pong, now);
  }
}

void Session::handle_hello_ack(const wire::HelloAck& ack, Micros now) {
  if (phase_ != Phase::kHello || requests_.type() != RL_MSG_HELLO) return;
  if (ack.session_id != cfg_.session_id) return;  // a stale reply from another session
  requests_.clear();
  hello_ack_ = ack;
  hello_acked_ = true;
  outage_since_us_ = -1;
  track_.buffer_capacity = ack.setpoint_capacity;
  stream_.set_robot_limits(ack.max_setpoints_per_frame, ack.setpoint_capacity);
  const bool align = (ack.capabilities & RL_CAP_INS) != 0 && cfg_.align_s > 0.0;
  align_until_us_ = now + (align ? static_cast<Micros>(cfg_.align_s * 1e6) : 0);
  note(
      now, SessionNote::Level::kInfo,
      fmt::format("robot {:#010x} firmware {}.{}.{}, protocol v{}, buffer {} samples", ack.robot_id,
                  ack.fw_major, ack.fw_minor, ack.fw_patch, ack.version, ack.setpoint_capacity));
  if (const auto why = detail::hello_ack_refusal(ack, cfg_.gains.controller)) {
    finish(now, Outcome::kRefused, *why);
    return;
  }
  if (resuming_ || (link_.stats().link_losses > 0 && !cfg_.resume)) {
    // The robot's odometry restarts at this HELLO (PROTOCOL.md 7.7): keep where it was.
    before_hello_ = detail::pose_before_hello(track_.last, track_.last_rx_us, last_traj_rx_us_,
                                              cfg_.params.lookahead_m);
    phase_ = Phase::kResync;
    timers_.set(Timer::kPhaseDeadline, now + cfg_.phase_timeout_us);
    return;
  }
  // Telemetry from before the HELLO_ACK is another session's (an earlier run's tail queued in
  // the port) or in the odometry frame the HELLO just reset: not the robot of this session.
  track_.last.reset();
  phase_ = Phase::kParams;
  send_acked(wire::SetParams{cfg_.params}, now);
}

void Session::handle_ack(std::uint16_t seq, std::uint8_t type, Micros now) {
  // A duplicate ACK of an earlier try, or of something no longer pending, is no news.
  if (!requests_.answers(type, seq)) return;
  requests_.clear();
  switch (type) {
    case RL_MSG_SET_PARAMS:
      note(now, SessionNote::Level::kInfo, "robot parameters acknowledged");
      phase_ = Phase::kGains;
      send_acked(wire::SetGains{cfg_.gains}, now);
      break;
    case RL_MSG_SET_GAINS:
      note(now, SessionNote::Level::kInfo,
           fmt::format("gains acknowledged ({})",
                       detail::controller_display_name(cfg_.gains.controller)));
      begin_prefill(now);
      break;
    case RL_MSG_START:
      note(now, SessionNote::Level::kInfo, "START acknowledged: running");
      phase_ = Phase::kRunning;
      last_traj_time_s_ = -cfg_.start_delay_ms / 1000.0;
      last_traj_rx_us_ = now;
      // TRAJ_DONE's own deadline, on this clock: the robot's trajectory time may stall.
      timers_.set(Timer::kPhaseDeadline,
                  now + Micros{cfg_.start_delay_ms} * 1000 +
                      static_cast<Micros>(stream_.reference()->duration() * 1e6) +
                      cfg_.done_timeout_us);
      break;
    case RL_MSG_STOP:
      note(now, SessionNote::Level::kInfo, "STOP acknowledged");
      timers_.set(Timer::kStopTimeout, now + cfg_.stop_timeout_us);
      break;
    case RL_MSG_ESTOP:
      note(now, SessionNote::Level::kWarn, "ESTOP acknowledged: motors off");
      finish(now, stop_outcome_, stop_reason_);
      break;
    default:
      break;
  }
}

void Session::handle_nack(const wire::Nack& n, Micros now) {
  using Route = detail::RequestTracker::NackRoute;
  if (n.acked_type == RL_MSG_SETPOINTS) {
    // SETPOINTS is never ACKed; a NACK of one sent on this link (PROTOCOL.md 8.4) means the
    // robot refuses the stream: the run cannot go on, except for the first
    // kDamagedSetpointNacks of a session: every frame we send is well formed, and a frame
    // damaged on the link passes the CRC-16 about once in 65536 (on a link that damages half
    // the frames, about once in 200 runs); its samples are resent as any missing ones. A robot
    // that truly refuses the stream refuses every frame, so the next NACKs come at once. Stale
    // NACKs (of an earlier link) are news only.
    const bool ours = static_cast<std::uint16_t>(n.acked_seq - run_first_seq_) <
                      static_cast<std::uint16_t>(tx_seq_ - run_first_seq_);
    const std::string why = detail::refusal_text(n);
    if (!ours || !(streaming() || phase_ == Phase::kStopping)) {
      note(now, SessionNote::Level::kWarn, why + " (not of this run: ignored)");
      return;
    }
    if (phase_ == Phase::kStopping) {
      note(now, SessionNote::Level::kWarn, why);
      return;
    }
    if (++setpoint_nacks_ <= kDamagedSetpointNacks) {
      note(now, SessionNote::Level::kWarn,
           fmt::format("{} (seq {}): taken as a frame damaged on the link that its CRC did not "
                       "catch ({} of {} tolerated); its samples are resent",
                       why, n.acked_seq, setpoint_nacks_, kDamagedSetpointNacks));
      return;
    }
    note(now, SessionNote::Level::kError, why);
    if (robot_moving()) {
      enter_stopping(now, Outcome::kRefused, why);
    } else {
      finish(now, Outcome::kRefused, why);
    }
    return;
  }
  switch (requests_.route(n, track_.last && moving_state(track_.last->state))) {
    case Route::kIgnore:
      return;
    case Route::kBusyWait:
      note(now, SessionNote::Level::kWarn, "robot is stopping an earlier run; will HELLO again");
      return;
    case Route::kBusyGiveUp:
      finish(now, Outcome::kRefused, detail::busy_text(cfg_.retry_interval_us));
      return;
    case Route::kAlreadyStarted:
      // The robot is already armed or running our trajectory: that is the acknowledgement.
      handle_ack(n.acked_seq, n.acked_type, now);
      return;
    case Route::kNothingToStop:
      finish(now, stop_outcome_, stop_reason_);
      return;
    case Route::kRefused:
      finish(now, Outcome::kRefused, detail::refusal_text(n));
      return;
  }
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
  if (e.code == RL_EV_SETPOINT_GAP && streaming()) {
    detail::SetpointStream::Frames frames;
    const auto said = stream_.on_gap(e.detail, now, stream_conditions(now), frames);
    send_frames(frames, said, now);
  }
  if (e.code == RL_EV_RESET && phase_ != Phase::kHello) {
    // The robot rebooted under us: whatever it had is gone.
    finish(now, Outcome::kFaulted, "robot reset during the run");
  }
}

void Session::handle_telemetry(const wire::Telemetry& t, Micros now) {
  track_.last = t;
  track_.last_rx_us = now;
  stream_.on_telemetry(t);
  if (track_.buffer_capacity >= t.free_slots)
    track_.buffer_fill = track_.buffer_capacity - t.free_slots;
  // TRAJ_DONE is latched until the next START (PROTOCOL.md 7.14): before our START is
  // acknowledged it is the previous run's. (Honoured in any phase, a second session on the same
  // robot stopped its run a lead before the end and called it completed.)
  if ((t.flags & RL_TF_TRAJ_DONE) && phase_ == Phase::kRunning && t.state == RL_ST_RUNNING)
    traj_done_ = true;
  if (moving_state(t.state)) {
    last_traj_time_s_ = t.traj_time_s;
    last_traj_rx_us_ = now;
    track_.traj_time_s = t.traj_time_s;
    track_.progress_s = segment_offset_s_ + std::max(0.0, t.traj_time_s);
  }

  if (awaiting_anchor_ && phase_ == Phase::kGains) {
    begin_prefill(now);
    return;
  }
  switch (phase_) {
    case Phase::kResync:
      resume_at(t, now);
      return;
    case Phase::kPrefill: {
      // All of the prefill sent (the pacing may have held part of it back) and held.
      const std::uint32_t want =
          std::min<std::uint32_t>(stream_.sent_upto(), stream_.sample_count());
      if (t.next_index >= want && want >= 2 && want >= stream_.prefill_target() &&
          now >= align_until_us_) {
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
          !requests_.pending()) {
        robot_stopped_itself(t, now);
        return;
      }
      // Streamed while START's ACK is awaited too: a START whose ACK was lost has the robot running
      // on the prefill for a retry interval or more.
      resend_lost(now);
      top_up(now, false);
      if (phase_ == Phase::kRunning && traj_done_ && stream_.all_sent()) {
        note(now, SessionNote::Level::kInfo, "trajectory done: stopping");
        enter_stopping(now, Outcome::kCompleted, "trajectory completed");
      }
      return;
    }
    case Phase::kStopping:
      stopping(t, now);
      return;
    default:
      return;
  }
}

void Session::resume_at(const wire::Telemetry& t, Micros now) {
  if (moving_state(t.state)) {
    if (!requests_.pending() && t.state != RL_ST_STOPPING)
      send_acked(wire::Stop{cfg_.stop_decel_mps2}, now);
    return;
  }
  if (!cfg_.resume) {
    finish(now, Outcome::kLinkLost,
           "link was lost; the robot is stopped (use --resume to continue)");
    return;
  }
  // Re-anchor the rest of the reference at the robot's pose and continue from there.
  const Pose2 pose = detail::controlled_pose(t, cfg_.params.lookahead_m);
  const detail::ResumeTiming timing{.last_traj_time_s = last_traj_time_s_,
                                    .last_traj_rx_us = last_traj_rx_us_,
                                    .lost_at_us = lost_at_us_,
                                    .lost_last_tx_us = lost_last_tx_us_,
                                    .reopened_us = reopened_us_,
                                    .last_rtt_ms = link_.last_rtt_ms(),
                                    .watchdog_ms = cfg_.params.watchdog_ms,
                                    .samples_sent = stream_.sent_upto(),
                                    .period_ms = cfg_.period_ms};
  const detail::ResumePlan plan =
      detail::plan_resume(stream_.reference(), before_hello_, timing, pose, cfg_.resume_ramp_s);
  stream_.set_reference(plan.rest);
  segment_offset_s_ += plan.t_resume_s;
  track_.duration_s = segment_offset_s_ + stream_.reference()->duration();
  resuming_ = false;
  note(
      now, SessionNote::Level::kWarn,
      fmt::format("resuming at t={:.2f} s, reference re-anchored at x={:.3f} y={:.3f} theta={:.3f}",
                  segment_offset_s_, pose.x, pose.y, pose.theta));
  phase_ = Phase::kParams;
  send_acked(wire::SetParams{cfg_.params}, now);
}

// ---- phase predicates -----------------------------------------------------------------------

bool Session::streaming() const {
  return phase_ == Phase::kRunning || phase_ == Phase::kPrefill || phase_ == Phase::kStart;
}

bool Session::robot_moving() const {
  return phase_ == Phase::kRunning ||
         (phase_ == Phase::kStart && track_.last && moving_state(track_.last->state));
}

// ---- timers ----------------------------------------------------------------------------------

bool Session::live(Timer t) const {
  switch (t) {
    case Timer::kRetry:
      return requests_.pending();
    case Timer::kLinkTimeout:  // until the robot answers HELLO, silence is no loss
      return phase_ != Phase::kHello;
    case Timer::kPing:
      return hello_acked_ && phase_ != Phase::kHello;
    case Timer::kHeartbeat:  // not before START: the robot's watchdog runs only while ARMED or
                             // RUNNING (PROTOCOL.md 8.6), and a slow line needs the bytes
      return hello_acked_ && phase_ != Phase::kParams && phase_ != Phase::kGains &&
             phase_ != Phase::kPrefill;
    case Timer::kStopTimeout:  // runs once STOP (or ESTOP) is acknowledged, not while retried
      return phase_ == Phase::kStopping && !requests_.pending();
    case Timer::kPhaseDeadline:
      return phase_ == Phase::kPrefill || phase_ == Phase::kResync || phase_ == Phase::kRunning;
    case Timer::kTopUp:
    case Timer::kBlindResend:
      return streaming();
  }
  return false;
}

bool Session::due(Timer t, Micros now) const {
  return live(t) && timers_.expired(t, now);
}

void Session::retry(Micros now) {
  const detail::RequestTracker::Retry r = requests_.retry(last_rx_us_);
  if (r.kind != detail::RequestTracker::Retry::Kind::kGiveUp) {
    ++link_.stats().retries;
    note(now, SessionNote::Level::kWarn, detail::retry_text(r));
    requests_.tried(send(requests_.message(), now), now);
    timers_.set(Timer::kRetry, now + cfg_.retry_interval_us);
  } else if (r.type == RL_MSG_STOP || r.type == RL_MSG_ESTOP) {
    stop_not_acknowledged(r.type, now);
  } else if (r.type == RL_MSG_HELLO && outage_since_us_ >= 0 &&
             now - outage_since_us_ < cfg_.reopen_window_us) {
    // A reopened port with a silent robot (RFCOMM, TCP: the device stays): the link is lost
    // again; the driver reopens it and the HELLOs start over, until the reopen window ends.
    link_failed(now, fmt::format("the robot does not answer HELLO on the reopened link ({:.1f} s "
                                 "of {:.1f} s)",
                                 static_cast<double>(now - outage_since_us_) / 1e6,
                                 static_cast<double>(cfg_.reopen_window_us) / 1e6));
  } else {
    finish(now, Outcome::kLinkLost, detail::give_up_text(r, cfg_.retry_interval_us));
  }
}

void Session::on_timer(Micros now) {
  if (phase_ == Phase::kIdle || phase_ == Phase::kDone) return;
  if (phase_ != Phase::kLinkLost) {
    if (due(Timer::kRetry, now)) retry(now);
    if (phase_ == Phase::kDone) return;
    if (due(Timer::kLinkTimeout, now)) {
      link_failed(now, fmt::format("no frames from the robot for {:.1f} s",
                                   static_cast<double>(now - last_rx_us_) / 1e6));
      return;
    }
    // The stream decides at every wake-up what is due (Timer::kTopUp only makes sure of one).
    if (streaming()) top_up(now, false);
    // The end of the reference has no deadline of its own: it is checked at every wake-up.
    if (phase_ == Phase::kRunning && !traj_done_ &&
        traj_time_estimate(now) >
            stream_.reference()->duration() + static_cast<double>(cfg_.done_timeout_us) / 1e6) {
      enter_stopping(now, Outcome::kFaulted, "robot did not report the end of the trajectory");
    }
    if (due(Timer::kStopTimeout, now)) {
      stop_timed_out(now);
      if (phase_ == Phase::kDone) return;
    }
    if (due(Timer::kPhaseDeadline, now)) {
      // A deadline fires once: left set, a running phase whose TRAJ_DONE had come (nothing to
      // do at its deadline) kept it due, and schedule() woke the session every microsecond
      // until the phase changed (found by fuzz_session: 5.8 M wake-ups in 16 s of run).
      timers_.stop(Timer::kPhaseDeadline);
      phase_deadline(now);
      if (phase_ == Phase::kDone) return;
    }
    if (due(Timer::kPing, now)) {
      send(link_.ping(now), now);
      timers_.set(Timer::kPing, now + cfg_.ping_interval_us);
    }
    if (due(Timer::kHeartbeat, now))
      send(wire::Heartbeat{static_cast<std::uint32_t>(now / 1000)}, now);
  }
  schedule(now);
}

void Session::schedule(Micros now) {
  if (phase_ == Phase::kDone || phase_ == Phase::kLinkLost) {
    wakeup_ = kNever;
    return;
  }
  const detail::StreamConditions c = stream_conditions(now);
  timers_.set(Timer::kTopUp, stream_.next_top_up(now));
  timers_.set(Timer::kBlindResend, stream_.next_blind_resend(c));
  // Woken at least every heartbeat_idle, which also checks the end of the reference in time.
  Micros w = now + cfg_.heartbeat_idle_us;
  if (const auto next = timers_.next([this](Timer t) { return live(t); })) w = std::min(w, *next);
  wakeup_ = std::max(w, now + 1);
}

}  // namespace ground
