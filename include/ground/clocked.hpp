// What the session driver, the in-process emulator and the real-time emulator server have in
// common: something driven by time, which says when it next has work and does the work due at
// a time it is given. An executor (io/executor.hpp) runs one in virtual time or against the wall
// clock; VirtualTime below is the pure part of that, with no clock and no waiting (the core
// never reads a clock).
//
// The contract, as Drake's Simulator has it for a System: time never goes back, and
// advance_to(t) is called only once t has come (t >= next_wakeup() in virtual time; against a
// wall clock t is the clock's reading, at or after the wake-up).
#pragma once

#include <cstdint>
#include <limits>

namespace ground {

using Micros = std::int64_t;  // [µs]

// A next_wakeup() of kNever: nothing to do until something outside happens (bytes arrive).
inline constexpr Micros kNever = std::numeric_limits<Micros>::max();

class Clocked {
 public:
  virtual ~Clocked() = default;
  // When it next has work [µs]; kNever when it has none of its own.
  virtual Micros next_wakeup() const = 0;
  // Does the work due at time t [µs].
  virtual void advance_to(Micros t) = 0;
  // True once it has nothing more to do: it is not woken again.
  virtual bool done() const { return false; }
};

// Virtual time: a clock that jumps from one wake-up of a Clocked to the next, exactly to it, so
// a run is the same on any machine at any speed. step() is the one definition of a virtual
// step; the executor paces it to the wall clock when asked to.
class VirtualTime {
 public:
  explicit VirtualTime(Clocked& clocked) : clocked_(clocked) {}

  // The next wake-up: kNever when the Clocked is done or has no wake-up.
  Micros next() const { return clocked_.done() ? kNever : clocked_.next_wakeup(); }
  // Advances to the next wake-up; false (nothing done) when there is none.
  bool step() {
    const Micros t = next();
    if (t == kNever) return false;
    now_ = t;
    clocked_.advance_to(t);
    return true;
  }
  // Steps until there is no wake-up left, as fast as it computes.
  void run() {
    while (step()) {
    }
  }
  // The time last advanced to [µs] (0 before the first step).
  Micros now() const { return now_; }

 private:
  Clocked& clocked_;
  Micros now_ = 0;
};

}  // namespace ground
