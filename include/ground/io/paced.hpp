// A decorator that makes a fast link (a pty, a socket) behave like a serial line of a given
// rate: every byte takes its wire time.
//
// Wire model (8N1): a byte is bits_per_byte = 10 bit times (start + 8 data + stop), so at
// baud B one byte takes 10 / B s (86.8 us at 115200; 1152 bytes = 100 ms). Bytes queue on
// the line and leave back to back; a byte is released to the inner link when its last bit
// would have arrived, i.e. byte k (1-based) of a burst starting at t0 is released at
// t0 + k * bits_per_byte / baud. Released bytes are grouped into one inner write per
// `quantum` (default 1 ms, about 11 bytes at 115200): no byte is ever early, at most a
// quantum late. With pace_reads, bytes read from the inner link are handed out at the same
// rate, so the other direction takes its wire time too. Timing uses asio steady timers;
// nothing sleeps.
//
// async_write completes when the write's last byte has been released (is "on the wire").
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "ground/io/asio.hpp"
#include "ground/io/link.hpp"

namespace ground::io {

struct PaceOptions {
  unsigned bits_per_byte = 10;              // 8N1: start + 8 data + stop
  bool pace_reads = true;                   // pace the incoming direction as well
  std::chrono::microseconds quantum{1000};  // [us] release granularity
};

class PacedLink final : public Link {
 public:
  // @throws ConfigError when inner is null, baud is 0, bits_per_byte is not in 1..64 or the
  // quantum is negative.
  PacedLink(asio::io_context& io, std::unique_ptr<Link> inner, unsigned baud,
            PaceOptions options = {});
  ~PacedLink() override;

  void async_read_some(std::span<std::uint8_t> buf, Handler h) override;
  void async_write(std::span<const std::uint8_t> data, Handler h) override;
  void close() override;
  std::string description() const override;  // "<inner> paced @115200"
  int native_handle() const noexcept override;

  // [ns] the wire time of one byte: bits_per_byte * 1e9 / baud.
  std::chrono::nanoseconds byte_time() const noexcept;

 private:
  struct State;
  std::shared_ptr<State> state_;
};

}  // namespace ground::io
