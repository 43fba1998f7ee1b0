// PacedLink: bytes take their wire time. Timing is asserted as a lower bound only (a loaded
// machine can only make things slower), never as an upper bound.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include "ground/error.hpp"
#include "ground/io/paced.hpp"
#include "ground/io/pty.hpp"
#include "io_test_util.hpp"

namespace ground::io {
namespace {

using ::testing::HasSubstr;
using namespace test;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

TEST(Paced, ByteTime) {
  asio::io_context io;
  auto [a, b] = make_memory_link_pair(io);
  PacedLink p(io, std::move(a), 115200);
  // 10 bits / 115200 bit/s = 86.805... us, rounded down to whole ns.
  EXPECT_EQ(p.byte_time(), std::chrono::nanoseconds(86805));
  EXPECT_EQ(p.description(), "memory end 0 paced @115200");
}

TEST(Paced, WritesTakeTheirWireTime) {
  // 1152 bytes * 10 bit / 115200 bit/s = 0.100 s. The bound is 80 ms.
  asio::io_context io;
  auto [a, b] = make_memory_link_pair(io);
  PacedLink paced(io, std::move(a), 115200);
  const auto data = pattern(1152, 5);
  auto r = Reader::start(*b, data.size());
  bool written = false;
  double write_ms = 0;
  const auto t0 = Clock::now();
  paced.async_write(data, [&](std::error_code ec, std::size_t n) {
    EXPECT_FALSE(ec);
    EXPECT_EQ(n, data.size());
    write_ms = ms_since(t0);
    written = true;
  });
  ASSERT_TRUE(run_until(io, [&] { return r->done() && written; }));
  const double read_ms = ms_since(t0);
  EXPECT_EQ(r->got, data);
  EXPECT_GE(write_ms, 80.0);  // the handler runs once the last byte is "on the wire"
  EXPECT_GE(read_ms, 80.0);
}

TEST(Paced, ReadsTakeTheirWireTimeToo) {
  asio::io_context io;
  auto [a, b] = make_memory_link_pair(io);
  PacedLink paced(io, std::move(a), 115200);
  const auto data = pattern(1152, 6);
  auto r = Reader::start(paced, data.size());
  const auto t0 = Clock::now();
  b->async_write(data, [](std::error_code, std::size_t) {});  // arrives at once, unpaced
  ASSERT_TRUE(run_until(io, [&] { return r->done(); }));
  EXPECT_GE(ms_since(t0), 80.0);
  EXPECT_EQ(r->got, data);
}

TEST(Paced, OverAPtyLikeTheEmulator) {
  // The emulator's arrangement: PacedLink over the robot end of a pty, the client on the slave.
  asio::io_context io;
  std::error_code ec;
  PtyPair pair = open_pty_pair(ec);
  ASSERT_FALSE(ec);
  const std::string path = pair.slave_path;
  PacedLink robot(io, std::make_unique<PtyLink>(io, std::move(pair)), 115200);
  std::string why;
  auto client = open_link(io, path, {}, ec, why);
  ASSERT_TRUE(client) << why;
  const auto data = pattern(1152, 8);
  auto r = Reader::start(*client, data.size());
  const auto t0 = Clock::now();
  robot.async_write(data, [](std::error_code e, std::size_t) { EXPECT_FALSE(e); });
  ASSERT_TRUE(run_until(io, [&] { return r->done(); }));
  EXPECT_GE(ms_since(t0), 80.0);
  EXPECT_EQ(r->got, data);
}

TEST(Paced, ManyWritesArriveInOrderAndCompleteInOrder) {
  asio::io_context io;
  auto [a, b] = make_memory_link_pair(io);
  PaceOptions o;
  o.pace_reads = false;
  PacedLink paced(io, std::move(a), 4000000, o);
  std::mt19937 rng(42);
  std::vector<std::uint8_t> all;
  std::vector<int> order;
  for (int i = 0; i < 100; ++i) {
    const auto chunk = pattern(rng() % 200, static_cast<std::uint32_t>(i));  // may be empty
    all.insert(all.end(), chunk.begin(), chunk.end());
    paced.async_write(chunk, [&order, i, size = chunk.size()](std::error_code ec, std::size_t n) {
      EXPECT_FALSE(ec);
      EXPECT_EQ(n, size);
      order.push_back(i);
    });
  }
  EXPECT_TRUE(order.empty());  // never from inside async_write
  auto r = Reader::start(*b, all.size());
  ASSERT_TRUE(run_until(io, [&] { return r->done() && order.size() == 100; }));
  EXPECT_EQ(r->got, all);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(order[static_cast<std::size_t>(i)], i);
}

TEST(Paced, CloseCancelsQueuedWrites) {
  asio::io_context io;
  auto [a, b] = make_memory_link_pair(io);
  PacedLink paced(io, std::move(a), 9600);  // 1 ms a byte: 1000 bytes are far from done
  std::error_code first, second;
  int calls = 0;
  paced.async_write(pattern(1000), [&](std::error_code ec, std::size_t) {
    first = ec;
    ++calls;
  });
  paced.async_write(pattern(10), [&](std::error_code ec, std::size_t) {
    second = ec;
    ++calls;
  });
  run_for(io, std::chrono::milliseconds(20));
  paced.close();
  ASSERT_TRUE(run_until(io, [&] { return calls == 2; }));
  EXPECT_EQ(first, std::errc::operation_canceled);
  EXPECT_EQ(second, std::errc::operation_canceled);
}

TEST(Paced, InnerDisconnectReachesTheReader) {
  asio::io_context io;
  auto [a, b] = make_memory_link_pair(io);
  PacedLink paced(io, std::move(a), 115200);
  auto r = Reader::start(paced, 100);
  b->async_write(bytes("tail"), [](std::error_code, std::size_t) {});
  b->close();
  ASSERT_TRUE(run_until(io, [&] { return r->done(); }));
  EXPECT_EQ(r->got, bytes("tail"));  // bytes before the disconnect are delivered first
  EXPECT_EQ(r->error, LinkErrc::kEof);
}

TEST(Paced, BadConstructionNamesTheValue) {
  asio::io_context io;
  auto [a, b] = make_memory_link_pair(io);
  try {
    PacedLink p(io, std::move(a), 0);
    FAIL() << "no throw";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("baud 0 is not a rate"));
  }
  PaceOptions o;
  o.bits_per_byte = 0;
  try {
    PacedLink p(io, std::move(b), 115200, o);
    FAIL() << "no throw";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("bits_per_byte 0 is not in 1..64"));
  }
}

}  // namespace
}  // namespace ground::io
