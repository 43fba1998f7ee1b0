// Runs a Clocked (ground/clocked.hpp) on an io_context: the one loop that advances time and
// wakes what is due, for the session driver on a real link, the in-process emulator and the
// real-time emulator server. As Drake's Simulator with set_target_realtime_rate, one executor
// serves virtual and wall-clock time:
//
//  - Virtual time (Time::kVirtual): the Clocked is advanced to each of its wake-ups in turn,
//    exactly to it (ground::VirtualTime), so the run does not depend on the machine. With a
//    target real-time rate r > 0, virtual time t is reached no sooner than (t - t0) / r of wall
//    time after start() (t0 the first wake-up); with r = 0, the default, as fast as it computes,
//    a batch of wake-ups per handler so that the io_context's other handlers (a signal_set's)
//    run in between.
//  - Wall-clock time (Time::kWall): time is the steady clock, in µs since the executor was
//    made; the Clocked is advanced to the clock's reading once its wake-up has come. Events
//    from outside (bytes read) reach it stamped with now(); after one it calls reschedule().
#pragma once

#include <chrono>
#include <functional>
#include <memory>

#include "ground/clocked.hpp"
#include "ground/io/asio.hpp"

namespace ground::io {

class Executor {
 public:
  enum class Time { kVirtual, kWall };

  // `clocked` must outlive the executor. The wall clock starts here.
  Executor(asio::io_context& io, Clocked& clocked, Time time);
  ~Executor();
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  // Virtual time: 1 follows the wall clock, 2 runs twice as fast, 0.5 at half speed; 0 (or
  // less) as fast as it computes. Ignored against the wall clock.
  void set_target_realtime_rate(double rate) { rate_ = rate > 0 ? rate : 0; }
  double target_realtime_rate() const { return rate_; }

  // Starts waking the Clocked; returns at once (run the io_context).
  void start();
  // The Clocked's wake-up moved other than by advance_to (an outside event): looks again.
  void reschedule();
  // Wakes it no more.
  void stop();
  bool running() const { return running_; }

  // [µs] Virtual time: the time last advanced to. Wall clock: the clock's reading.
  Micros now() const;

  // Called once, when the Clocked is found done (it is not woken again).
  std::function<void()> on_done;

 private:
  void run_virtual();
  void arm_wall();
  void finish();

  asio::io_context& io_;
  Clocked& clocked_;
  Time time_;
  double rate_ = 0;
  VirtualTime virtual_;
  asio::steady_timer timer_;
  std::chrono::steady_clock::time_point epoch_;  // wall clock: time 0; virtual: start()
  Micros t0_ = 0;                                // virtual: the first wake-up
  bool running_ = false;
  bool armed_ = false;  // a timer wait is pending for armed_at_
  Micros armed_at_ = 0;
  bool posted_ = false;  // virtual: a batch is posted or a pacing wait pending
  std::shared_ptr<bool> alive_;
};

}  // namespace ground::io
