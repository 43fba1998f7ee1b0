// What the session measures of its link (the shape of quinn-proto's connection/stats.rs and the
// round-trip estimate of its paths.rs): bytes and frames each way, frames lost robot -> ground
// (header sequence gaps, and their moving average), round trips and the clock offset from
// PING/PONG. From these, the two figures the setpoint stream is sized by: the fraction of bytes
// the link loses and the setpoint timeout.
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <utility>
#include <vector>

#include "ground/session/timers.hpp"
#include "ground/wire.hpp"

namespace ground {

// Live link statistics.
struct LinkStats {
  rl_decoder_stats decoder{};  // framing counters (CRC errors, COBS errors, ...)
  std::uint64_t unpack_errors = 0;
  std::uint64_t rx_bytes = 0, tx_bytes = 0;
  std::uint64_t rx_frames = 0, tx_frames = 0;
  std::uint64_t rx_seq_gaps = 0;     // frames lost robot -> ground (header sequence gaps)
  std::uint64_t retries = 0;         // retransmitted HELLO/SET_*/START/STOP
  std::uint64_t samples_sent = 0;    // setpoint samples sent, retransmissions included
  std::uint64_t samples_resent = 0;  // selective-repeat retransmissions (copies included)
  std::uint64_t link_losses = 0;
  std::vector<double> rtt_ms;  // every PING round trip [ms]
  double clock_offset_ms = 0;  // robot clock minus ground clock, last estimate [ms]
};

namespace detail {

class LinkMeter {
 public:
  // Counters the meter does not keep itself (retries, link losses, the decoder's and the
  // stream's) are the session's to fill in.
  LinkStats& stats() { return stats_; }
  const LinkStats& stats() const { return stats_; }

  void on_tx(std::size_t bytes, bool frame) {
    stats_.tx_bytes += bytes;
    if (frame) ++stats_.tx_frames;
  }
  void on_rx_bytes(std::size_t bytes) { stats_.rx_bytes += bytes; }
  // A valid frame from the robot with header seq `seq`: a gap since the previous one counts as
  // frames lost (a jump of 1000 or more is the robot restarting its sequence, not losses).
  void on_rx_frame(std::uint16_t seq);
  // The link was reopened: the next frame's seq is not compared with the last one.
  void forget_rx_seq() { last_rx_seq_.reset(); }

  // The next PING, sent at now (the last 8 are kept to match their PONGs).
  wire::Ping ping(Micros now);
  // A PONG at now: the round trip less the robot's turnaround, and the NTP-style clock offset.
  void on_pong(const wire::Pong& pong, Micros now);

  double last_rtt_ms() const { return stats_.rtt_ms.empty() ? 0.0 : stats_.rtt_ms.back(); }
  // The robot's frames lost on the way, a moving average over ~50 frames.
  double frame_loss() const { return frame_loss_; }
  // That loss as a fraction of bytes at the frames' mean length. The downlink's losses stand
  // for the uplink's: a Bluetooth link fades both ways.
  double byte_loss() const;
  // How long after a sample was sent telemetry should show it [µs]: the worst of the last four
  // round trips, two telemetry periods and 20 ms.
  Micros setpoint_timeout(std::uint16_t telemetry_period_ms) const;

 private:
  LinkStats stats_;
  std::optional<std::uint16_t> last_rx_seq_;
  double frame_loss_ = 0;
  std::uint32_t ping_id_ = 0;
  std::deque<std::pair<std::uint32_t, Micros>> pings_;  // id, sent
};

}  // namespace detail
}  // namespace ground
