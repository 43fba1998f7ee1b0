#include "ground/emu/inprocess.hpp"

#include <chrono>
#include <thread>
#include <vector>

namespace ground::emu {

InProcessRun::InProcessRun(Session& session, EmuRobot& robot, const Scenario& scenario, InProcessOptions options)
    : session_(session),
      robot_(robot),
      opt_(options),
      up_(scenario.uplink, scenario.seed * 2654435761u + 1),
      down_(scenario.downlink, scenario.seed * 2654435761u + 2) {}

InProcessResult InProcessRun::run(const volatile std::sig_atomic_t* interrupts) {
  using clock = std::chrono::steady_clock;
  const auto wall0 = clock::now();
  InProcessResult res;
  const Micros limit = static_cast<Micros>(opt_.max_time_s * 1e6);
  const Micros truth_every = static_cast<Micros>(opt_.truth_every_s * 1e6);
  const Micros reopen_after = static_cast<Micros>(opt_.reopen_after_s * 1e6);
  Micros next_truth = 0;
  Micros lost_at = -1;
  std::sig_atomic_t seen = 0;
  std::vector<std::uint8_t> buf;
  buf.reserve(512);

  Micros t = 0;
  session_.start(t);
  for (; t <= limit; t += EmuRobot::kPlantPeriodUs) {
    if (interrupts && *interrupts != seen) {
      seen = *interrupts;
      if (seen == 1) {
        session_.request_stop(t);
      } else {
        session_.request_estop(t);
      }
    }
    // Ground -> robot.
    buf.clear();
    if (up_.receive(t, buf) > 0) robot_.deliver(buf);
    robot_.step(t);
    if (robot_.has_tx()) {
      const std::vector<std::uint8_t> out = robot_.take_tx();
      down_.send(out, t);
    }
    // Robot -> ground.
    buf.clear();
    if (down_.receive(t, buf) > 0) {
      if (on_bytes) on_bytes(runlog::RecordKind::kRx, t, buf);
      session_.on_bytes(buf, t);
    }
    if (t >= session_.next_wakeup()) session_.on_timer(t);
    if (session_.phase() == Phase::kLinkLost) {
      // The emulated link is never gone for good: it "reopens" like a USB adapter would.
      if (lost_at < 0) lost_at = t;
      if (t - lost_at >= reopen_after) {
        lost_at = -1;
        session_.link_reopened(t);
      }
    }
    if (session_.has_output()) {
      const std::vector<std::uint8_t> out = session_.take_output();
      if (on_bytes) on_bytes(runlog::RecordKind::kTx, t, out);
      up_.send(out, t);
    }
    if (on_note) {
      for (const SessionNote& n : session_.take_notes()) on_note(n);
    }
    if (on_truth && t >= next_truth) {
      on_truth(robot_.truth());
      next_truth = t + truth_every;
    }
    ++res.steps;
    if (opt_.realtime) std::this_thread::sleep_until(wall0 + std::chrono::microseconds(t));
    if (session_.done()) break;
  }
  res.virtual_s = static_cast<double>(t) / 1e6;
  res.wall_s = std::chrono::duration<double>(clock::now() - wall0).count();
  return res;
}

}  // namespace ground::emu
