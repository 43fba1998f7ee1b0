// The emulated robot behind its serial link: bytes for it cross the scenario's uplink
// impairments, its answers the downlink's. The one place that steps a robot on its channels,
// shared by the in-process run (virtual time) and the real-time server (emu_rt/).
//
// Times are microseconds on the caller's clock. Deterministic for the scenario's seed.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "ground/emu/channel.hpp"
#include "ground/emu/robot.hpp"
#include "ground/emu/scenario.hpp"

namespace ground::emu {

class LinkedRobot {
 public:
  // Channels seeded from scenario.seed; `robot` must outlive this.
  LinkedRobot(EmuRobot& robot, const Scenario& scenario, Micros truth_every_us = 10'000);

  // Bytes from the ground enter the uplink at time t.
  void send(std::span<const std::uint8_t> bytes, Micros t) { up_.send(bytes, t); }
  // One plant step at t: the uplink bytes arrived by t reach the robot's UART, the robot
  // steps (firmware service + 1 ms of plant), what it wrote enters the downlink.
  void step(Micros t);
  // Appends the bytes that reached the ground by t; returns how many.
  std::size_t receive(Micros t, std::vector<std::uint8_t>& out) { return down_.receive(t, out); }
  // Hands the robot's truth to `hook` (when set) at t, when truth_every_us has passed since it
  // last did.
  void sample_truth(Micros t, const std::function<void(const Truth&)>& hook);

  EmuRobot& robot() { return robot_; }
  const EmuRobot& robot() const { return robot_; }
  const ByteChannel& uplink() const { return up_; }
  const ByteChannel& downlink() const { return down_; }

 private:
  EmuRobot& robot_;
  ByteChannel up_, down_;
  Micros truth_every_us_;
  Micros next_truth_us_ = 0;
  std::vector<std::uint8_t> buf_;
};

}  // namespace ground::emu
