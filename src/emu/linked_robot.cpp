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
  if (hook && t >= next_truth_us_) {
    hook(robot_.truth());
    next_truth_us_ = t + truth_every_us_;
  }
}

}  // namespace ground::emu
