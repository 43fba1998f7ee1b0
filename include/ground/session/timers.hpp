// The session's timer table: every deadline the session keeps, in one place, and the one answer
// to "when next?" (the shape of quinn-proto's connection/timer.rs).
//
// Two kinds of entry:
//  - deadlines the session sets when the thing that starts them happens (a try sent, a frame
//    received, a PING sent, anything sent, the STOP phase entered) and checks in on_timer()
//    with expired();
//  - wake-ups the setpoint stream asks for (its next top-up, its next blind resend), set just
//    before each answer: the stream decides what to send each time it is called, the table
//    only makes sure it is called in time.
// Which entries count depends on the session's phase; the session passes that as `live`, so the
// condition is written once, for on_timer() and next_wakeup() alike.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>

namespace ground {

using Micros = std::int64_t;  // host monotonic time [µs]

namespace detail {

inline constexpr Micros kNever = std::numeric_limits<Micros>::max();  // no wake-up wanted

enum class Timer : std::uint8_t {
  kRetry,        // next try of the pending acknowledged request (HELLO, SET_*, START, STOP, ESTOP)
  kLinkTimeout,  // link_timeout after the last frame from the robot: the link is lost
  kPing,         // next PING
  kHeartbeat,    // heartbeat_idle after the last frame sent: HEARTBEAT
  kStopTimeout,  // stop_timeout after STOP (or ESTOP, or the robot stopping by itself)
  kTopUp,        // the setpoint stream's next top-up
  kBlindResend,  // the setpoint stream's next blind resend (no telemetry for a setpoint timeout)
  kPhaseDeadline,  // the current phase's own deadline (prefill, resync, running)
};
inline constexpr std::size_t kTimerCount = 8;

class TimerTable {
 public:
  void set(Timer t, Micros at) { at_[index(t)] = at; }
  // Sets the timer to `at`, or stops it when `at` is empty.
  void set(Timer t, std::optional<Micros> at) { at_[index(t)] = at; }
  void stop(Timer t) { at_[index(t)].reset(); }
  std::optional<Micros> get(Timer t) const { return at_[index(t)]; }
  // Set, and due at or before now.
  bool expired(Timer t, Micros now) const {
    const auto& at = at_[index(t)];
    return at && *at <= now;
  }
  // The earliest of the set timers for which live(t) is true; empty when there is none.
  template <class Live>
  std::optional<Micros> next(Live&& live) const {
    std::optional<Micros> best;
    for (std::size_t i = 0; i < kTimerCount; ++i) {
      const auto t = static_cast<Timer>(i);
      if (!at_[i] || !live(t)) continue;
      if (!best || *at_[i] < *best) best = at_[i];
    }
    return best;
  }

 private:
  static constexpr std::size_t index(Timer t) { return static_cast<std::size_t>(t); }
  std::array<std::optional<Micros>, kTimerCount> at_{};
};

}  // namespace detail
}  // namespace ground
