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
