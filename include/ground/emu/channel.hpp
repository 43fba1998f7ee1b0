// One direction of the emulated serial link: serialisation at the baud rate, latency with
// jitter, byte drops, bit flips and burst outages, applied to the byte stream.
//
// Deterministic for a seed: the same bytes sent at the same (virtual) times arrive the same.
// Times are microseconds on the caller's clock (virtual time in-process, monotonic time in
// process mode). Order is preserved: a byte never overtakes an earlier one.
#pragma once

#include <cstdint>
#include <deque>
#include <random>
#include <span>
#include <vector>

#include "ground/jsonconf.hpp"

namespace ground::emu {

using Micros = std::int64_t;

struct LinkImpairments {
  double latency_ms = 0;      // [ms] one-way base latency
  double jitter_ms = 0;       // [ms] extra latency, uniform in [0, jitter], drawn per write
  double drop_rate = 0;       // probability that a byte is lost
  double flip_rate = 0;       // probability that a byte arrives with one bit flipped
  double outage_rate_hz = 0;  // [1/s] burst outages (Poisson arrivals)
  double outage_ms = 0;       // [ms] length of each outage: bytes sent during one are lost
  unsigned baud = 0;          // [bit/s] 8N1 serialisation (10 bits a byte); 0 = no limit

  bool ideal() const {
    return latency_ms == 0 && jitter_ms == 0 && drop_rate == 0 && flip_rate == 0 &&
           outage_rate_hz == 0 && baud == 0;
  }
  static const jsonconf::Table<LinkImpairments>& table();
};

struct ChannelStats {
  std::uint64_t bytes_sent = 0;
  std::uint64_t bytes_dropped = 0;  // by drop_rate
  std::uint64_t bytes_lost_in_outage = 0;
  std::uint64_t bytes_flipped = 0;
  std::uint64_t outages = 0;  // outages that swallowed at least one byte
};

class ByteChannel {
 public:
  ByteChannel(const LinkImpairments& impairments, std::uint64_t seed);

  // Bytes enter the wire at time now.
  void send(std::span<const std::uint8_t> bytes, Micros now);
  // Appends to out every byte that has arrived by now; returns how many.
  std::size_t receive(Micros now, std::vector<std::uint8_t>& out);
  // Arrival time of the next queued byte, or INT64_MAX when none is queued.
  Micros next_arrival() const;
  bool idle() const { return queue_.empty(); }

  const ChannelStats& stats() const { return stats_; }
  const LinkImpairments& impairments() const { return imp_; }

 private:
  double uniform();  // [0, 1), from the 53 high bits: the same on every standard library
  bool in_outage(Micros t);
  void schedule_outage(Micros from);

  LinkImpairments imp_;
  std::mt19937_64 rng_;                                // its sequence is fixed by the C++ standard
  std::deque<std::pair<Micros, std::uint8_t>> queue_;  // arrival time, byte
  Micros wire_free_us_ = 0;  // when the transmitter finishes the bytes queued so far
  Micros last_arrival_us_ = 0;
  Micros outage_start_us_ = -1;  // current or next outage
  Micros outage_end_us_ = -1;
  bool outage_hit_ = false;
  ChannelStats stats_;
};

}  // namespace ground::emu
