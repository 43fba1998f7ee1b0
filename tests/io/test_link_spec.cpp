// Port-spec parsing and validation, error classification, and the in-memory link pair.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cerrno>

#include "ground/error.hpp"
#include "ground/io/link.hpp"
#include "ground/io/rfcomm.hpp"
#include "ground/io/tcp.hpp"
#include "io_test_util.hpp"

namespace ground::io {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;
using namespace test;

std::string config_error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no ConfigError)";
}

TEST(LinkSpec, TtyPathsAreSerial) {
  for (const char* path : {"/dev/rfcomm0", "/dev/ttyUSB0", "/dev/ttyACM1", "/dev/pts/7", "ttyS0"}) {
    const LinkSpec s = parse_link_spec(path);
    EXPECT_EQ(s.kind, LinkKind::kSerial) << path;
    EXPECT_EQ(s.path, path);
  }
}

TEST(LinkSpec, TcpHostPort) {
  LinkSpec s = parse_link_spec("tcp://127.0.0.1:5760");
  EXPECT_EQ(s.kind, LinkKind::kTcp);
  EXPECT_EQ(s.host, "127.0.0.1");
  EXPECT_EQ(s.port, 5760);
  s = parse_link_spec("tcp://[::1]:65535");
  EXPECT_EQ(s.host, "::1");
  EXPECT_EQ(s.port, 65535);
  s = parse_link_spec("tcp://robot.local:1");
  EXPECT_EQ(s.host, "robot.local");
  EXPECT_EQ(s.port, 1);
}

TEST(LinkSpec, TcpErrorsNameTheProblem) {
  EXPECT_THAT(config_error_of([] { parse_link_spec("tcp://127.0.0.1"); }),
              HasSubstr("port 'tcp://127.0.0.1': missing ':PORT'"));
  EXPECT_THAT(config_error_of([] { parse_link_spec("tcp://127.0.0.1:0"); }),
              HasSubstr("port number '0' is not in 1..65535"));
  EXPECT_THAT(config_error_of([] { parse_link_spec("tcp://127.0.0.1:65536"); }),
              HasSubstr("port number '65536' is not in 1..65535"));
  EXPECT_THAT(config_error_of([] { parse_link_spec("tcp://h:12x"); }),
              HasSubstr("port number '12x'"));
  EXPECT_THAT(config_error_of([] { parse_link_spec("tcp://:80"); }), HasSubstr("missing host"));
  EXPECT_THAT(config_error_of([] { parse_link_spec("tcp://::1:80"); }),
              HasSubstr("must be in brackets"));
}

TEST(LinkSpec, RfcommAddressAndChannel) {
  LinkSpec s = parse_link_spec("rfcomm://00:11:22:aa:BB:cc");
  EXPECT_EQ(s.kind, LinkKind::kRfcomm);
  EXPECT_EQ(s.mac, (std::array<std::uint8_t, 6>{0x00, 0x11, 0x22, 0xAA, 0xBB, 0xCC}));
  EXPECT_EQ(s.channel, 1);  // default
  s = parse_link_spec("rfcomm://00:11:22:AA:BB:CC/30");
  EXPECT_EQ(s.channel, 30);
}

TEST(LinkSpec, MalformedMacIsConfigError) {
  for (const char* bad :
       {"rfcomm://00:11:22:AA:BB", "rfcomm://00:11:22:AA:BB:CG", "rfcomm://00-11-22-AA-BB-CC",
        "rfcomm://0011.22AA.BBCC", "rfcomm://00:11:22:AA:BB:CC:DD", "rfcomm://"}) {
    EXPECT_THAT(config_error_of([&] { validate_link_spec(bad, {}); }),
                HasSubstr("malformed Bluetooth address"))
        << bad;
  }
  EXPECT_THAT(config_error_of([] { validate_link_spec("rfcomm://00:11:22:AA:BB/1", {}); }),
              HasSubstr("port 'rfcomm://00:11:22:AA:BB/1': malformed Bluetooth address "
                        "'00:11:22:AA:BB'; expected six hex pairs"));
}

TEST(LinkSpec, RfcommChannelRange) {
  EXPECT_THAT(config_error_of([] { parse_link_spec("rfcomm://00:11:22:AA:BB:CC/0"); }),
              HasSubstr("RFCOMM channel '0' is not in 1..30"));
  EXPECT_THAT(config_error_of([] { parse_link_spec("rfcomm://00:11:22:AA:BB:CC/31"); }),
              HasSubstr("RFCOMM channel '31' is not in 1..30"));
  EXPECT_THAT(config_error_of([] { parse_link_spec("rfcomm://00:11:22:AA:BB:CC/"); }),
              HasSubstr("missing channel"));
}

TEST(LinkSpec, EmptyAndUnknownScheme) {
  EXPECT_THAT(config_error_of([] { parse_link_spec(""); }), StartsWith("no port given"));
  EXPECT_THAT(config_error_of([] { parse_link_spec("udp://1.2.3.4:5"); }),
              HasSubstr("unknown scheme 'udp://'; expected a tty path"));
}

TEST(LinkSpec, BaudValidatedForTtysOnly) {
  LinkOptions o;
  o.baud = 12345;
  const std::string text = config_error_of([&] { validate_link_spec("/dev/ttyUSB0", o); });
  EXPECT_THAT(text, StartsWith("baud 12345 is not a standard serial rate; valid rates: 50, 75, "));
  EXPECT_THAT(text, HasSubstr("57600, 115200, 230400"));
  EXPECT_THAT(text, HasSubstr(", 4000000"));
  // The rate does not matter for a socket.
  EXPECT_NO_THROW(validate_link_spec("tcp://127.0.0.1:5760", o));
  o.baud = 115200;
  EXPECT_NO_THROW(validate_link_spec("/dev/ttyUSB0", o));
  o.baud = 0;
  EXPECT_THAT(config_error_of([&] { validate_link_spec("/dev/ttyUSB0", o); }),
              StartsWith("baud 0 is not a standard serial rate"));
  o.connect_timeout = std::chrono::milliseconds(0);
  EXPECT_EQ(config_error_of([&] { validate_link_spec("tcp://127.0.0.1:1", o); }),
            "connect timeout 0 ms is not positive");
}

TEST(LinkSpec, StandardBauds) {
  const auto b = standard_bauds();
  ASSERT_EQ(b.size(), 30u);
  EXPECT_EQ(b.front(), 50u);
  EXPECT_EQ(b.back(), 4000000u);
  EXPECT_TRUE(std::is_sorted(b.begin(), b.end()));
  EXPECT_TRUE(is_standard_baud(115200));
  EXPECT_TRUE(is_standard_baud(9600));
  EXPECT_FALSE(is_standard_baud(115201));
}

TEST(LinkSpec, OpenLinkReportsBadSpecAsInvalidArgument) {
  asio::io_context io;
  std::error_code ec;
  std::string why;
  LinkOptions o;
  o.baud = 1234;
  auto link = open_link(io, "/dev/ttyUSB0", o, ec, why);
  EXPECT_EQ(link, nullptr);
  EXPECT_EQ(ec, std::errc::invalid_argument);
  EXPECT_THAT(why, StartsWith("baud 1234 is not a standard serial rate"));

  bool called = false;
  async_open_link(io, "rfcomm://nope", {}, [&](std::error_code e, std::string w, auto l) {
    called = true;
    EXPECT_EQ(e, std::errc::invalid_argument);
    EXPECT_THAT(w, HasSubstr("malformed Bluetooth address 'nope'"));
    EXPECT_EQ(l, nullptr);
  });
  EXPECT_FALSE(called);  // never from inside the call
  EXPECT_TRUE(run_until(io, [&] { return called; }));
}

TEST(ListenSpec, LoopbackOnlyUnlessAllowed) {
  EXPECT_EQ(parse_listen_spec("tcp://127.0.0.1:0", {}).port, 0);
  EXPECT_EQ(parse_listen_spec("tcp://127.0.0.2:5760", {}).host, "127.0.0.2");
  EXPECT_EQ(parse_listen_spec("tcp://[::1]:5760", {}).host, "::1");
  EXPECT_EQ(parse_listen_spec("tcp://localhost:5760", {}).host, "localhost");
  for (const char* remote : {"tcp://0.0.0.0:5760", "tcp://192.168.1.10:5760", "tcp://[::]:1",
                             "tcp://robot.example:5760"}) {
    EXPECT_THAT(config_error_of([&] { parse_listen_spec(remote, {}); }),
                HasSubstr("is not a loopback address; the emulator would be reachable from the "
                          "network. Use 127.0.0.1, or allow it explicitly (--allow-remote)"))
        << remote;
  }
  ListenOptions allow;
  allow.allow_non_loopback = true;
  EXPECT_EQ(parse_listen_spec("tcp://0.0.0.0:5760", allow).host, "0.0.0.0");
  EXPECT_THAT(config_error_of([] { parse_listen_spec("/dev/pts/1", {}); }),
              HasSubstr("expected tcp://HOST:PORT"));
}

TEST(IsDisconnect, Classification) {
  const auto sys = [](int e) { return std::error_code(e, std::system_category()); };
  EXPECT_TRUE(is_disconnect(make_error_code(LinkErrc::kEof)));
  for (int e :
       {EIO, ECONNRESET, EPIPE, ENXIO, ENODEV, ECONNABORTED, ENOTCONN, ETIMEDOUT, EHOSTDOWN}) {
    EXPECT_TRUE(is_disconnect(sys(e))) << e;
  }
  EXPECT_FALSE(is_disconnect({}));
  EXPECT_FALSE(is_disconnect(sys(ECANCELED)));  // our own close()
  EXPECT_FALSE(is_disconnect(sys(EINVAL)));
  EXPECT_FALSE(is_disconnect(sys(EAGAIN)));
  EXPECT_EQ(make_error_code(LinkErrc::kEof).message(),
            "end of file: the other side closed the link");
}

TEST(MemoryLink, BothWaysThenEofOnClose) {
  asio::io_context io;
  auto [a, b] = make_memory_link_pair(io);
  const auto ping = pattern(3000, 1);
  const auto pong = pattern(700, 2);
  auto at_b = Reader::start(*b, ping.size());
  auto at_a = Reader::start(*a, pong.size());
  std::size_t written = 0;
  a->async_write(ping, [&](std::error_code ec, std::size_t n) {
    EXPECT_FALSE(ec);
    written += n;
  });
  b->async_write(pong, [&](std::error_code ec, std::size_t n) {
    EXPECT_FALSE(ec);
    written += n;
  });
  ASSERT_TRUE(run_until(io, [&] { return at_a->done() && at_b->done() && written == 3700; }));
  EXPECT_EQ(at_b->got, ping);
  EXPECT_EQ(at_a->got, pong);

  auto eof = Reader::start(*b, 1);
  a->close();
  ASSERT_TRUE(run_until(io, [&] { return eof->done(); }));
  EXPECT_EQ(eof->error, LinkErrc::kEof);
  EXPECT_TRUE(is_disconnect(eof->error));

  std::error_code wec;
  bool wdone = false;
  b->async_write(ping, [&](std::error_code ec, std::size_t) {
    wec = ec;
    wdone = true;
  });
  ASSERT_TRUE(run_until(io, [&] { return wdone; }));
  EXPECT_EQ(wec, std::errc::broken_pipe);
  EXPECT_TRUE(is_disconnect(wec));
}

TEST(MemoryLink, DestroyedLinkDropsItsHandlers) {
  asio::io_context io;
  auto [a, b] = make_memory_link_pair(io);
  std::vector<std::uint8_t> buf(16);
  bool called = false;
  a->async_read_some(buf, [&](std::error_code, std::size_t) { called = true; });
  a.reset();
  run_for(io, std::chrono::milliseconds(30));
  EXPECT_FALSE(called);
}

}  // namespace
}  // namespace ground::io
