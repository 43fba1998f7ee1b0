// How a run ends: a controlled STOP (the end of the reference, an interrupt, a fault), its
// escalation to ESTOP (no ACK, no STOPPED in time, a second interrupt), the robot stopping by
// itself, and the outcome. Timer::kStopTimeout runs from STOP (or ESTOP, or the robot's own stop).
#include <fmt/core.h>

#include "ground/session.hpp"

namespace ground {
namespace {

using detail::kNever;
using detail::Timer;

bool at_rest_state(std::uint8_t s) {
  return s == RL_ST_READY || s == RL_ST_STOPPED || s == RL_ST_IDLE;
}

}  // namespace

void Session::enter_stopping(Micros now, Outcome outcome, std::string why) {
  stop_outcome_ = outcome;
  stop_reason_ = std::move(why);
  phase_ = Phase::kStopping;
  timers_.set(Timer::kStopTimeout, now + cfg_.stop_timeout_us);
  send_acked(wire::Stop{cfg_.stop_decel_mps2}, now);
}

void Session::finish(Micros now, Outcome outcome, std::string why) {
  if (phase_ == Phase::kDone) return;
  phase_ = Phase::kDone;
  outcome_ = outcome;
  outcome_text_ = std::move(why);
  requests_.clear();
  note(now, outcome == Outcome::kCompleted ? SessionNote::Level::kInfo : SessionNote::Level::kError,
       fmt::format("session {}: {}", outcome_name(outcome), outcome_text_));
  wakeup_ = kNever;
}

void Session::phase_deadline(Micros now) {
  const double waited_s = static_cast<double>(cfg_.phase_timeout_us) / 1e6;
  switch (phase_) {
    case Phase::kPrefill:
      finish(now, Outcome::kFaulted,
             fmt::format("robot did not confirm the prefill within {:.1f} s (it holds samples "
                         "below {} of the {} sent)",
                         waited_s, stream_.robot_next(), stream_.sent_upto()));
      return;
    case Phase::kResync:
      finish(now, Outcome::kFaulted,
             fmt::format("robot did not report being at rest within {:.1f} s of the new HELLO_ACK",
                         waited_s));
      return;
    case Phase::kRunning:
      if (!traj_done_) {
        enter_stopping(now, Outcome::kFaulted,
                       "robot did not report the end of the trajectory in time");
      }
      return;
    default:
      return;
  }
}

void Session::request_stop(Micros now) {
  const Micros silent_limit = cfg_.silent_interrupt_us > 0
                                  ? cfg_.silent_interrupt_us
                                  : Micros{cfg_.params.watchdog_ms} * 1000;  // the watchdog
  if ((phase_ == Phase::kStart || phase_ == Phase::kRunning || phase_ == Phase::kStopping) &&
      now - last_rx_us_ >= silent_limit) {
    // Nothing heard for as long as the robot's watchdog: a STOP would only be retried into
    // a dead link. The robot's watchdog stops it; the user gets the exit at once.
    finish(now, Outcome::kInterrupted,
           fmt::format("interrupted by the user; nothing heard from the robot for {:.1f} s: its "
                       "watchdog stops it",
                       static_cast<double>(now - last_rx_us_) / 1e6));
    return;
  }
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
  timers_.set(Timer::kStopTimeout, now + cfg_.stop_timeout_us);
  estop_sent_ = true;
  send_acked(wire::Estop{}, now);
  schedule(now);
}

void Session::stop_timed_out(Micros now) {
  if (!estop_sent_) {
    note(now, SessionNote::Level::kError, "robot did not stop in time: sending ESTOP");
    stop_outcome_ =
        stop_outcome_ == Outcome::kInterrupted ? Outcome::kInterrupted : Outcome::kFaulted;
    stop_reason_ = "robot did not report STOPPED in time; ESTOP sent";
    estop_sent_ = true;
    send_acked(wire::Estop{}, now);
  } else {
    finish(now, stop_outcome_, stop_reason_);
  }
}

void Session::stop_not_acknowledged(std::uint8_t type, Micros now) {
  if (type == RL_MSG_STOP) {
    note(now, SessionNote::Level::kError, "STOP not acknowledged: sending ESTOP");
    estop_sent_ = true;
    send_acked(wire::Estop{}, now);
  } else {
    finish(now, stop_outcome_ == Outcome::kCompleted ? Outcome::kLinkLost : stop_outcome_,
           "ESTOP not acknowledged by the robot");
  }
}

void Session::robot_stopped_itself(const wire::Telemetry& t, Micros now) {
  std::string why = "robot stopped by itself";
  if (t.flags & RL_TF_UNDERRUN) why = "robot stopped: setpoint buffer underrun";
  if (t.flags & RL_TF_WATCHDOG) why = "robot stopped: link watchdog expired";
  if (t.state == RL_ST_ESTOP) why = "robot is in emergency stop";
  note(now, SessionNote::Level::kError, why);
  stop_outcome_ = Outcome::kFaulted;
  stop_reason_ = why;
  phase_ = Phase::kStopping;
  timers_.set(Timer::kStopTimeout, now + cfg_.stop_timeout_us);
  if (t.state != RL_ST_STOPPING) finish(now, Outcome::kFaulted, why);
}

void Session::stopping(const wire::Telemetry& t, Micros now) {
  // STOPPED, or at rest once the STOP was acknowledged (a robot that never started ACKs a STOP
  // and stays READY).
  if (t.state == RL_ST_STOPPED || (estop_sent_ && t.state == RL_ST_ESTOP) ||
      (at_rest_state(t.state) && (!requests_.pending() || stop_outcome_ == Outcome::kFaulted))) {
    finish(now, stop_outcome_, stop_reason_);
  }
}

}  // namespace ground
