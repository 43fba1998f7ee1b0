// In-process emulation: the ground session and the emulated robot in lock step, in virtual
// time. Used by `ground tx --emulate`, `ground bench`, the tests.
//
// A Clocked (ground/clocked.hpp) woken every virtual millisecond: bytes that reached the robot
// are delivered, the robot steps (firmware service + 1 ms of plant), its output enters the
// downlink channel, bytes that reached the ground go to the session, the session's timers run
// when due and its output enters the uplink channel, then the truth is sampled. Deterministic
// for a scenario seed, whoever runs it: run() as fast as it computes, or an io::Executor (as
// fast, or paced to the wall clock with a target real-time rate).
#pragma once

#include <cstdint>
#include <functional>
#include <span>

#include "ground/clocked.hpp"
#include "ground/emu/linked_robot.hpp"
#include "ground/emu/robot.hpp"
#include "ground/runlog.hpp"
#include "ground/session.hpp"

namespace ground::emu {

struct InProcessOptions {
  double max_time_s = 3600;  // [s] virtual time limit (the session ends long before)
  double reopen_after_s =
      0.2;  // [s] a lost link "comes back" after this (the channels are virtual)
  double truth_every_s = 0.01;  // [s] on_truth period
};

struct InProcessResult {
  double virtual_s = 0;     // [s] virtual time simulated
  double wall_s = 0;        // [s] wall time it took (run() only)
  std::uint64_t steps = 0;  // plant steps
  double speedup() const { return wall_s > 0 ? virtual_s / wall_s : 0; }
};

class InProcessRun : public Clocked {
 public:
  using BytesHook = std::function<void(runlog::RecordKind, Micros, std::span<const std::uint8_t>)>;

  InProcessRun(Session& session, EmuRobot& robot, const Scenario& scenario,
               InProcessOptions options = {});

  // Runs until the session is done (or the time limit), as fast as it computes.
  InProcessResult run();
  // What has run so far (wall_s is run()'s).
  InProcessResult result() const;

  // Ctrl-C: asks the session for a controlled STOP (an ESTOP) at the next step, as the
  // session's own request_stop (request_estop) would at that virtual time.
  void request_stop() { ++stops_; }
  void request_estop() { ++estops_; }

  // Clocked: one step every virtual millisecond from 0; done with the session or the limit.
  Micros next_wakeup() const override { return t_; }
  void advance_to(Micros t) override;
  bool done() const override;

  BytesHook on_bytes;                          // every byte the ground sent / received
  std::function<void(const Truth&)> on_truth;  // the robot's truth every truth_every_s
  std::function<void(const SessionNote&)> on_note;

  const ByteChannel& uplink() const { return robot_.uplink(); }
  const ByteChannel& downlink() const { return robot_.downlink(); }

 private:
  Session& session_;
  LinkedRobot robot_;
  InProcessOptions opt_;
  Micros limit_, reopen_after_;
  Micros t_ = 0;         // the next step
  Micros last_ = 0;      // the last step
  Micros lost_at_ = -1;  // when the session last found the link lost
  std::uint64_t steps_ = 0;
  unsigned stops_ = 0, estops_ = 0;  // requested and not yet passed on
  double wall_s_ = 0;
  std::vector<std::uint8_t> buf_;
};

}  // namespace ground::emu
