#include "ground/emu/channel.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ground::emu {

const jsonconf::Table<LinkImpairments>& LinkImpairments::table() {
  static const jsonconf::Table<LinkImpairments> t = [] {
    jsonconf::Table<LinkImpairments> t;
    t.field("latency_ms", &LinkImpairments::latency_ms)
        .unit("ms")
        .range(0, 10000)
        .def(0.0)
        .doc("one-way base latency");
    t.field("jitter_ms", &LinkImpairments::jitter_ms)
        .unit("ms")
        .range(0, 10000)
        .def(0.0)
        .doc("extra latency, uniform in [0, jitter], per write");
    t.field("drop_rate", &LinkImpairments::drop_rate)
        .unit("1")
        .range(0, 1)
        .def(0.0)
        .doc("probability that a byte is lost");
    t.field("flip_rate", &LinkImpairments::flip_rate)
        .unit("1")
        .range(0, 1)
        .def(0.0)
        .doc("probability that a byte has one bit flipped");
    t.field("outage_rate_hz", &LinkImpairments::outage_rate_hz)
        .unit("1/s")
        .range(0, 100)
        .def(0.0)
        .doc("burst outages per second (Poisson)");
    t.field("outage_ms", &LinkImpairments::outage_ms)
        .unit("ms")
        .range(0, 60000)
        .def(0.0)
        .doc("length of each burst outage");
    t.field("baud", &LinkImpairments::baud)
        .unit("bit/s")
        .range(0, 4000000)
        .def(0)
        .doc("8N1 serialisation rate, 0 for no limit");
    return t;
  }();
  return t;
}

ByteChannel::ByteChannel(const LinkImpairments& impairments, std::uint64_t seed)
    : imp_(impairments), rng_(seed) {}

double ByteChannel::uniform() {
  return static_cast<double>(rng_() >> 11) * 0x1.0p-53;
}

void ByteChannel::schedule_outage(Micros from) {
  // Exponential gap to the next outage start, measured from the end of the previous one.
  const double gap_s = -std::log(1.0 - uniform()) / imp_.outage_rate_hz;
  outage_start_us_ = from + static_cast<Micros>(gap_s * 1e6);
  outage_end_us_ = outage_start_us_ + static_cast<Micros>(imp_.outage_ms * 1000.0);
  outage_hit_ = false;
}

bool ByteChannel::in_outage(Micros t) {
  if (imp_.outage_rate_hz <= 0 || imp_.outage_ms <= 0) return false;
  if (outage_start_us_ < 0) schedule_outage(0);
  while (t > outage_end_us_) schedule_outage(outage_end_us_);
  if (t < outage_start_us_) return false;
  if (!outage_hit_) {
    outage_hit_ = true;  // count outages that swallowed at least one byte
    ++stats_.outages;
  }
  return true;
}

void ByteChannel::send(std::span<const std::uint8_t> bytes, Micros now) {
  if (bytes.empty()) return;
  const Micros jitter =
      imp_.jitter_ms > 0 ? static_cast<Micros>(uniform() * imp_.jitter_ms * 1000.0) : 0;
  const Micros latency = static_cast<Micros>(imp_.latency_ms * 1000.0) + jitter;
  // Byte times are fractional microseconds (86.8 us at 115200): accumulate them in double.
  if (wire_free_us_ < now) wire_free_us_ = now;
  const double byte_us = imp_.baud > 0 ? 10.0e6 / imp_.baud : 0.0;
  double t_wire = static_cast<double>(wire_free_us_);
  for (std::uint8_t b : bytes) {
    ++stats_.bytes_sent;
    t_wire += byte_us;
    const auto sent_at = static_cast<Micros>(t_wire);
    if (in_outage(sent_at)) {
      ++stats_.bytes_lost_in_outage;
      continue;
    }
    if (imp_.drop_rate > 0 && uniform() < imp_.drop_rate) {
      ++stats_.bytes_dropped;
      continue;
    }
    if (imp_.flip_rate > 0 && uniform() < imp_.flip_rate) {
      b = static_cast<std::uint8_t>(b ^ (1u << (rng_() % 8u)));
      ++stats_.bytes_flipped;
    }
    const Micros arrival = std::max(last_arrival_us_, sent_at + latency);
    last_arrival_us_ = arrival;
    queue_.emplace_back(arrival, b);
  }
  wire_free_us_ = static_cast<Micros>(std::ceil(t_wire));
}

std::size_t ByteChannel::receive(Micros now, std::vector<std::uint8_t>& out) {
  std::size_t n = 0;
  while (!queue_.empty() && queue_.front().first <= now) {
    out.push_back(queue_.front().second);
    queue_.pop_front();
    ++n;
  }
  return n;
}

Micros ByteChannel::next_arrival() const {
  return queue_.empty() ? std::numeric_limits<Micros>::max() : queue_.front().first;
}

}  // namespace ground::emu
