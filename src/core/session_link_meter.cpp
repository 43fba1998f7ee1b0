#include <algorithm>
#include <cmath>

#include "ground/session/link_meter.hpp"

namespace ground::detail {
namespace {

constexpr double kLossWeight = 1.0 / 50.0;  // weight of one frame in the downlink loss average

}  // namespace

void LinkMeter::on_rx_frame(std::uint16_t seq) {
  ++stats_.rx_frames;
  if (last_rx_seq_) {
    const auto gap = static_cast<std::uint16_t>(seq - *last_rx_seq_ - 1u);
    if (gap != 0 && gap < 1000) {
      stats_.rx_seq_gaps += gap;
      frame_loss_ = 1.0 - (1.0 - frame_loss_) * std::pow(1.0 - kLossWeight, gap);
    }
  }
  frame_loss_ *= 1.0 - kLossWeight;
  last_rx_seq_ = seq;
}

wire::Ping LinkMeter::ping(Micros now) {
  wire::Ping ping;
  ping.id = ++ping_id_;
  ping.ground_time_us = static_cast<std::uint32_t>(now);
  pings_.emplace_back(ping.id, now);
  while (pings_.size() > 8) pings_.pop_front();
  return ping;
}

void LinkMeter::on_pong(const wire::Pong& pong, Micros now) {
  for (auto it = pings_.begin(); it != pings_.end(); ++it) {
    if (it->first != pong.id) continue;
    const Micros sent = it->second;
    // PROTOCOL.md 7.12: the robot's own time between receiving the PING and queueing the PONG
    // is not part of the round trip (modulo 2^32, like every robot time).
    const std::uint32_t turnaround_us = pong.robot_tx_us - pong.robot_rx_us;
    stats_.rtt_ms.push_back(static_cast<double>(now - sent - static_cast<Micros>(turnaround_us)) /
                            1000.0);
    // NTP-style offset: robot midpoint minus ground midpoint, on the robot's 32-bit clock.
    const std::uint32_t robot_mid = pong.robot_rx_us + (pong.robot_tx_us - pong.robot_rx_us) / 2u;
    const auto ground_mid = static_cast<std::uint32_t>((sent + now) / 2);
    stats_.clock_offset_ms =
        static_cast<double>(static_cast<std::int32_t>(robot_mid - ground_mid)) / 1000.0;
    pings_.erase(pings_.begin(), it + 1);
    return;
  }
}

double LinkMeter::byte_loss() const {
  if (frame_loss_ < 1e-3 || stats_.rx_frames == 0) return 0.0;
  const double frames = static_cast<double>(stats_.rx_frames + stats_.rx_seq_gaps);
  const double mean_len = std::max(8.0, static_cast<double>(stats_.rx_bytes) / frames);
  return 1.0 - std::pow(1.0 - std::min(frame_loss_, 0.99), 1.0 / mean_len);
}

Micros LinkMeter::setpoint_timeout(std::uint16_t telemetry_period_ms) const {
  // A sample sent at ts reaches the robot about half a round trip later, shows up in the next
  // telemetry (one telemetry period at most), which takes the other half back. The worst of the
  // last four round trips covers jitter; one more period and 20 ms cover the wire time of a
  // burst of frames. Too short only costs a needless resend (the robot ignores what it holds).
  const std::vector<double>& rtt_ms = stats_.rtt_ms;
  double worst_ms = 0;
  const std::size_t n = rtt_ms.size();
  for (std::size_t i = n > 4 ? n - 4 : 0; i < n; ++i) worst_ms = std::max(worst_ms, rtt_ms[i]);
  const double period_ms = std::max<double>(telemetry_period_ms, 1.0);
  return static_cast<Micros>((worst_ms + 2.0 * period_ms + 20.0) * 1000.0);
}

}  // namespace ground::detail
