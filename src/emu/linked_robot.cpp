#include "ground/emu/linked_robot.hpp"

namespace ground::emu {

LinkedRobot::LinkedRobot(EmuRobot& robot, const Scenario& scenario, Micros truth_every_us)
    : robot_(robot),
      up_(scenario.uplink, scenario.seed * 2654435761u + 1),
      down_(scenario.downlink, scenario.seed * 2654435761u + 2),
      truth_every_us_(truth_every_us) {
  buf_.reserve(512);
}

void LinkedRobot::step(Micros t) {
  buf_.clear();
  if (up_.receive(t, buf_) > 0) robot_.deliver(buf_);
  robot_.step(t);
  if (robot_.has_tx()) down_.send(robot_.take_tx(), t);
}

void LinkedRobot::sample_truth(Micros t, const std::function<void(const Truth&)>& hook) {
  if (!hook || t < next_truth_us_) return;
  // A sample is taken at a control tick, where the firmware's reference pairs with the state
  // (EmuRobot::truth). When the tick phase is not that of the sampling (the real-time emulator
  // re-bases its ticks after an overrun on a loaded host), the sample waits for the next tick:
  // sampled off the ticks, no sample had a reference for the rest of the run. At most the
  // longest control period (50 ms) late, so samples keep coming when nothing ticks. Sampling
  // finer than the control period (a test of every plant step) is never delayed.
  constexpr Micros kMaxWaitForTickUs = 50'000;
  const Micros tick_us = Micros{robot_.firmware().control_period_ms} * 1000;
  if (truth_every_us_ >= tick_us && !robot_.ticked_now() && t < next_truth_us_ + kMaxWaitForTickUs)
    return;
  hook(robot_.truth());
  next_truth_us_ = t + truth_every_us_;
}

}  // namespace ground::emu
