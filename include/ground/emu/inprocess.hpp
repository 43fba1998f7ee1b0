// In-process emulation: the ground session and the emulated robot in lock step, in virtual
// time, as fast as the CPU allows. Used by `ground tx --emulate`, `ground bench`, the tests.
//
// Every virtual millisecond: bytes that reached the robot are delivered, the robot steps
// (firmware service + 1 ms of plant), its output enters the downlink channel, bytes that
// reached the ground go to the session, the session's timers run when due and its output
// enters the uplink channel. Deterministic for a scenario seed.
#pragma once

#include <csignal>
#include <cstdint>
#include <functional>
#include <span>

#include "ground/emu/channel.hpp"
#include "ground/emu/robot.hpp"
#include "ground/runlog.hpp"
#include "ground/session.hpp"

namespace ground::emu {

struct InProcessOptions {
  double max_time_s = 3600;      // [s] virtual time limit (the session ends long before)
  double reopen_after_s = 0.2;   // [s] a lost link "comes back" after this (the channels are virtual)
  double truth_every_s = 0.01;   // [s] on_truth period
  bool realtime = false;         // pace virtual time to the wall clock (for watching it)
};

struct InProcessResult {
  double virtual_s = 0;          // [s] virtual time simulated
  double wall_s = 0;             // [s] wall time it took
  std::uint64_t steps = 0;       // plant steps
  double speedup() const { return wall_s > 0 ? virtual_s / wall_s : 0; }
};

class InProcessRun {
 public:
  using BytesHook = std::function<void(runlog::RecordKind, Micros, std::span<const std::uint8_t>)>;

  InProcessRun(Session& session, EmuRobot& robot, const Scenario& scenario, InProcessOptions options = {});

  // Runs until the session is done (or the time limit). `interrupts` (a counter a signal
  // handler increments) is polled every step: the first increment asks the session for a
  // STOP, the next for an ESTOP.
  InProcessResult run(const volatile std::sig_atomic_t* interrupts = nullptr);

  BytesHook on_bytes;                             // every byte the ground sent / received
  std::function<void(const Truth&)> on_truth;     // the robot's truth every truth_every_s
  std::function<void(const SessionNote&)> on_note;

  const ByteChannel& uplink() const { return up_; }
  const ByteChannel& downlink() const { return down_; }

 private:
  Session& session_;
  EmuRobot& robot_;
  InProcessOptions opt_;
  ByteChannel up_, down_;
};

}  // namespace ground::emu
