// The emulated byte channel: wire time at the baud, latency, order, drops, flips, outages,
// determinism for a seed.
#include <gtest/gtest.h>

#include <numeric>
#include <vector>

#include "ground/emu/channel.hpp"

using ground::emu::ByteChannel;
using ground::emu::LinkImpairments;

namespace {
std::vector<std::uint8_t> ramp(std::size_t n) {
  std::vector<std::uint8_t> v(n);
  std::iota(v.begin(), v.end(), std::uint8_t{0});
  return v;
}
}  // namespace

TEST(Channel, IdealDeliversAtOnce) {
  ByteChannel c({}, 1);
  const auto data = ramp(100);
  c.send(data, 5000);
  std::vector<std::uint8_t> out;
  EXPECT_EQ(c.receive(5000, out), 100u);
  EXPECT_EQ(out, data);
}

TEST(Channel, BaudAndLatency) {
  LinkImpairments imp;
  imp.baud = 115200;
  imp.latency_ms = 10;
  ByteChannel c(imp, 1);
  // 1152 bytes at 115200 baud 8N1 = 1152 * 10 / 115200 s = 100 ms of wire time, + 10 ms latency.
  c.send(ramp(1152), 0);
  std::vector<std::uint8_t> out;
  EXPECT_EQ(c.receive(10'000, out), 0u);  // first byte ends at 86.8 us + 10 ms
  EXPECT_EQ(c.receive(10'087, out), 1u);
  EXPECT_EQ(c.receive(60'000, out), 575u);  // (60000 - 10000) / 86.806 = 576.0 bytes in total
  EXPECT_EQ(c.receive(109'999, out), 1151u - 576u);
  EXPECT_EQ(c.receive(110'001, out), 1u);
  EXPECT_EQ(out, ramp(1152));
}

TEST(Channel, JitterNeverReorders) {
  LinkImpairments imp;
  imp.latency_ms = 5;
  imp.jitter_ms = 20;
  ByteChannel c(imp, 42);
  std::vector<std::uint8_t> sent;
  for (int k = 0; k < 200; ++k) {
    const std::vector<std::uint8_t> chunk = {static_cast<std::uint8_t>(k)};
    c.send(chunk, k * 1000);
    sent.push_back(static_cast<std::uint8_t>(k));
  }
  std::vector<std::uint8_t> out;
  c.receive(1'000'000, out);
  EXPECT_EQ(out, sent);
}

TEST(Channel, DropsAndFlipsAtTheirRates) {
  LinkImpairments imp;
  imp.drop_rate = 0.01;
  imp.flip_rate = 0.001;
  ByteChannel c(imp, 7);
  const std::vector<std::uint8_t> data(200000, 0x55);
  c.send(data, 0);
  std::vector<std::uint8_t> out;
  c.receive(1, out);
  const auto& s = c.stats();
  // Binomial(200000, 0.01): mean 2000, sd 44.5; flips Binomial(~198000, 0.001): mean 198, sd 14.
  EXPECT_NEAR(static_cast<double>(s.bytes_dropped), 2000.0, 250.0);
  EXPECT_NEAR(static_cast<double>(s.bytes_flipped), 198.0, 70.0);
  EXPECT_EQ(out.size(), data.size() - s.bytes_dropped);
  std::size_t changed = 0;
  for (auto b : out) changed += b != 0x55;
  EXPECT_EQ(changed, s.bytes_flipped);
}

TEST(Channel, OutagesSwallowBytes) {
  LinkImpairments imp;
  imp.outage_rate_hz = 1.0;
  imp.outage_ms = 200;
  ByteChannel c(imp, 3);
  // One byte per ms for 100 s: outages of 200 ms about once a second (after each one ends).
  for (int ms = 0; ms < 100000; ++ms) {
    const std::uint8_t b = 1;
    c.send(std::span(&b, 1), static_cast<std::int64_t>(ms) * 1000);
  }
  const auto& s = c.stats();
  // Expected lost fraction 0.2 / (1 + 0.2) = 1/6 of 100000.
  EXPECT_NEAR(static_cast<double>(s.bytes_lost_in_outage), 100000.0 / 6.0, 3000.0);
  EXPECT_NEAR(static_cast<double>(s.outages), 100.0 / 1.2, 25.0);
}

TEST(Channel, SameSeedSameResult) {
  LinkImpairments imp;
  imp.drop_rate = 0.05;
  imp.flip_rate = 0.05;
  imp.jitter_ms = 3;
  std::vector<std::uint8_t> a, b;
  ByteChannel c1(imp, 99), c2(imp, 99);
  for (int k = 0; k < 100; ++k) {
    c1.send(ramp(50), k * 100);
    c2.send(ramp(50), k * 100);
  }
  c1.receive(10'000'000, a);
  c2.receive(10'000'000, b);
  EXPECT_EQ(a, b);
}
