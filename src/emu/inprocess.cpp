#include "ground/emu/inprocess.hpp"

#include <chrono>
#include <vector>

namespace ground::emu {

InProcessRun::InProcessRun(Session& session, EmuRobot& robot, const Scenario& scenario,
                           InProcessOptions options)
    : session_(session),
      robot_(robot, scenario, static_cast<Micros>(options.truth_every_s * 1e6)),
      opt_(options),
      limit_(static_cast<Micros>(options.max_time_s * 1e6)),
      reopen_after_(static_cast<Micros>(options.reopen_after_s * 1e6)) {
  buf_.reserve(512);
}

bool InProcessRun::done() const {
  return session_.done() || t_ > limit_;
}

void InProcessRun::advance_to(Micros t) {
  if (steps_ == 0) session_.start(t);
  for (; stops_ > 0; --stops_) session_.request_stop(t);
  for (; estops_ > 0; --estops_) session_.request_estop(t);
  // Ground -> robot.
  robot_.step(t);
  // Robot -> ground.
  buf_.clear();
  if (robot_.receive(t, buf_) > 0) {
    if (on_bytes) on_bytes(runlog::RecordKind::kRx, t, buf_);
    session_.on_bytes(buf_, t);
  }
  if (t >= session_.next_wakeup()) session_.on_timer(t);
  if (session_.phase() == Phase::kLinkLost) {
    // The emulated link is never gone for good: it "reopens" like a USB adapter would.
    if (lost_at_ < 0) lost_at_ = t;
    if (t - lost_at_ >= reopen_after_) {
      lost_at_ = -1;
      session_.link_reopened(t);
    }
  }
  if (session_.has_output()) {
    const std::vector<std::uint8_t> out = session_.take_output();
    if (on_bytes) on_bytes(runlog::RecordKind::kTx, t, out);
    robot_.send(out, t);
  }
  if (on_note) {
    for (const SessionNote& n : session_.take_notes()) on_note(n);
  }
  robot_.sample_truth(t, on_truth);
  ++steps_;
  last_ = t;
  t_ = t + EmuRobot::kPlantPeriodUs;
}

InProcessResult InProcessRun::result() const {
  InProcessResult res;
  // The time the run ended at: its last step when the session is done, else the first step
  // past the limit.
  res.virtual_s = static_cast<double>(session_.done() ? last_ : t_) / 1e6;
  res.wall_s = wall_s_;
  res.steps = steps_;
  return res;
}

InProcessResult InProcessRun::run() {
  const auto wall0 = std::chrono::steady_clock::now();
  VirtualTime(*this).run();
  wall_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return result();
}

}  // namespace ground::emu
