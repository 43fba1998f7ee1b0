// Helpers for the transport tests: every asynchronous test runs its io_context with a
// deadline, so a bug shows as a failed expectation, never as a hung test.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "ground/io/asio.hpp"
#include "ground/io/link.hpp"

namespace ground::io::test {

using namespace std::chrono_literals;

// Runs io until pred() holds or the deadline passes; returns pred().
inline bool run_until(asio::io_context& io, const std::function<bool()>& pred,
                      std::chrono::milliseconds deadline = 5000ms) {
  auto guard = asio::make_work_guard(io);
  const auto end = std::chrono::steady_clock::now() + deadline;
  io.restart();
  while (!pred() && std::chrono::steady_clock::now() < end) io.run_one_for(10ms);
  return pred();
}

// Runs io for a fixed time (to show that something does NOT happen).
inline void run_for(asio::io_context& io, std::chrono::milliseconds d) {
  run_until(
      io, [] { return false; }, d);
}

// Reads from link until `want` bytes arrived or a read fails; state shared with the caller.
struct Reader : std::enable_shared_from_this<Reader> {
  Link* link = nullptr;
  std::size_t want = 0;
  std::vector<std::uint8_t> got;
  std::error_code error;
  bool failed = false;
  std::vector<std::uint8_t> buf = std::vector<std::uint8_t>(512);

  static std::shared_ptr<Reader> start(Link& l, std::size_t want) {
    auto r = std::make_shared<Reader>();
    r->link = &l;
    r->want = want;
    r->next();
    return r;
  }
  bool done() const { return failed || got.size() >= want; }
  void next() {
    if (got.size() >= want) return;
    link->async_read_some(buf, [self = shared_from_this()](std::error_code ec, std::size_t n) {
      self->got.insert(self->got.end(), self->buf.begin(),
                       self->buf.begin() + static_cast<std::ptrdiff_t>(n));
      if (ec) {
        self->error = ec;
        self->failed = true;
        return;
      }
      self->next();
    });
  }
};

inline std::vector<std::uint8_t> bytes(const std::string& s) {
  return {s.begin(), s.end()};
}

// A fixed-seed pattern of n bytes (a 32-bit LCG), so mismatches are reproducible.
inline std::vector<std::uint8_t> pattern(std::size_t n, std::uint32_t seed = 12345) {
  std::vector<std::uint8_t> v(n);
  for (auto& b : v) {
    seed = seed * 1664525u + 1013904223u;
    b = static_cast<std::uint8_t>(seed >> 24);
  }
  return v;
}

}  // namespace ground::io::test
