// TCP client and listener over real loopback sockets; RFCOMM on this kernel.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <cerrno>

#include "ground/io/rfcomm.hpp"
#include "ground/io/tcp.hpp"
#include "io_test_util.hpp"

namespace ground::io {
namespace {

using ::testing::AnyOf;
using ::testing::HasSubstr;
using ::testing::StartsWith;
using namespace test;

bool nodelay(int fd) {
  int v = 0;
  socklen_t len = sizeof v;
  return getsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &v, &len) == 0 && v != 0;
}

struct Tcp : ::testing::Test {
  void SetUp() override {
    std::error_code ec;
    std::string why;
    acceptor = TcpAcceptor::open(io, "tcp://127.0.0.1:0", {}, ec, why);
    ASSERT_TRUE(acceptor) << why;
    ASSERT_NE(acceptor->port(), 0);
    spec = "tcp://127.0.0.1:" + std::to_string(acceptor->port());
  }
  void accept_one() {
    acceptor->async_accept([this](std::error_code ec, std::unique_ptr<Link> l) {
      accept_error = ec;
      server = std::move(l);
      accepted = true;
    });
  }

  asio::io_context io;
  std::unique_ptr<TcpAcceptor> acceptor;
  std::string spec;
  std::unique_ptr<Link> server;
  std::error_code accept_error;
  bool accepted = false;
};

TEST_F(Tcp, ClientAgainstLocalAcceptorBothWays) {
  EXPECT_EQ(acceptor->description(), "tcp listen 127.0.0.1:" + std::to_string(acceptor->port()));
  accept_one();
  std::unique_ptr<Link> client;
  bool opened = false;
  async_open_link(io, spec, {}, [&](std::error_code ec, std::string why, std::unique_ptr<Link> l) {
    EXPECT_FALSE(ec) << why;
    client = std::move(l);
    opened = true;
  });
  ASSERT_TRUE(run_until(io, [&] { return opened && accepted; }));
  ASSERT_TRUE(client);
  ASSERT_TRUE(server) << accept_error.message();
  EXPECT_EQ(client->description(), "tcp 127.0.0.1:" + std::to_string(acceptor->port()));
  EXPECT_THAT(server->description(),
              StartsWith("tcp 127.0.0.1:" + std::to_string(acceptor->port()) + " from 127.0.0.1:"));
  EXPECT_TRUE(nodelay(client->native_handle()));
  EXPECT_TRUE(nodelay(server->native_handle()));

  const auto up = pattern(100000, 11);
  const auto down = pattern(5000, 12);
  auto at_server = Reader::start(*server, up.size());
  auto at_client = Reader::start(*client, down.size());
  int writes = 0;
  // Several writes started at once go out in order.
  for (std::size_t off = 0; off < up.size(); off += 10000) {
    client->async_write(std::span(up).subspan(off, 10000), [&](std::error_code ec, std::size_t n) {
      EXPECT_FALSE(ec);
      EXPECT_EQ(n, 10000u);
      ++writes;
    });
  }
  server->async_write(down, [&](std::error_code ec, std::size_t) {
    EXPECT_FALSE(ec);
    ++writes;
  });
  ASSERT_TRUE(
      run_until(io, [&] { return at_server->done() && at_client->done() && writes == 11; }));
  EXPECT_EQ(at_server->got, up);
  EXPECT_EQ(at_client->got, down);

  // The client goes away: the server's read reports a disconnect.
  auto gone = Reader::start(*server, 1);
  client.reset();
  ASSERT_TRUE(run_until(io, [&] { return gone->done(); }));
  EXPECT_EQ(gone->error, LinkErrc::kEof);
  EXPECT_TRUE(is_disconnect(gone->error));
}

TEST_F(Tcp, SynchronousOpen) {
  accept_one();
  std::error_code ec;
  std::string why;
  auto client = open_link(io, spec, {}, ec, why);
  ASSERT_TRUE(client) << why;
  ASSERT_TRUE(run_until(io, [&] { return accepted; }));
  ASSERT_TRUE(server);
  auto r = Reader::start(*client, 2);
  server->async_write(bytes("hi"), [](std::error_code, std::size_t) {});
  ASSERT_TRUE(run_until(io, [&] { return r->done(); }));
  EXPECT_EQ(r->got, bytes("hi"));
}

TEST_F(Tcp, WritingToAClosedPeerIsADisconnect) {
  accept_one();
  std::error_code ec;
  std::string why;
  auto client = open_link(io, spec, {}, ec, why);
  ASSERT_TRUE(client) << why;
  ASSERT_TRUE(run_until(io, [&] { return accepted; }));
  server.reset();
  // The first write may still be accepted by the kernel; the RST it provokes fails a later one.
  std::error_code wec;
  const auto data = pattern(4096);
  ASSERT_TRUE(run_until(io, [&] {
    if (!wec) {
      client->async_write(data, [&](std::error_code e, std::size_t) {
        if (e) wec = e;
      });
    }
    return static_cast<bool>(wec);
  }));
  EXPECT_TRUE(is_disconnect(wec)) << wec.message();
}

TEST_F(Tcp, ConnectionRefused) {
  const std::uint16_t port = acceptor->port();
  acceptor.reset();  // nothing listens there any more
  std::error_code ec;
  std::string why;
  const std::string target = "tcp://127.0.0.1:" + std::to_string(port);
  EXPECT_EQ(open_link(io, target, {}, ec, why), nullptr);
  EXPECT_EQ(ec, std::errc::connection_refused);
  EXPECT_EQ(why, "tcp 127.0.0.1:" + std::to_string(port) +
                     ": connection refused (nothing is listening there; for the emulator: ground "
                     "emu --listen tcp://127.0.0.1:" +
                     std::to_string(port) + ")");
}

TEST_F(Tcp, AddressInUse) {
  std::error_code ec;
  std::string why;
  EXPECT_EQ(TcpAcceptor::open(io, spec, {}, ec, why), nullptr);
  EXPECT_EQ(ec, std::errc::address_in_use);
  EXPECT_EQ(why, "listen " + spec + ": address in use (another program listens on port " +
                     std::to_string(acceptor->port()) + ")");
}

TEST_F(Tcp, NonLoopbackListenRefusedUnlessAllowed) {
  std::error_code ec;
  std::string why;
  EXPECT_EQ(TcpAcceptor::open(io, "tcp://0.0.0.0:0", {}, ec, why), nullptr);
  EXPECT_EQ(ec, std::errc::invalid_argument);
  EXPECT_THAT(why, HasSubstr("0.0.0.0 is not a loopback address"));
  ListenOptions allow;
  allow.allow_non_loopback = true;
  auto any = TcpAcceptor::open(io, "tcp://0.0.0.0:0", allow, ec, why);
  EXPECT_TRUE(any) << why;
}

TEST_F(Tcp, CloseCancelsAPendingAccept) {
  accept_one();
  acceptor->close();
  ASSERT_TRUE(run_until(io, [&] { return accepted; }));
  EXPECT_EQ(accept_error, std::errc::operation_canceled);
  EXPECT_EQ(server, nullptr);
}

TEST(TcpTimeout, ConnectGivesUpAtTheDeadline) {
  // A listener that never accepts, with its backlog full: Linux drops further SYNs, so the
  // next connect gets no answer at all, like a host that is off.
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ASSERT_EQ(::listen(fd, 0), 0);
  socklen_t len = sizeof addr;
  ASSERT_EQ(::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len), 0);
  const std::string spec = "tcp://127.0.0.1:" + std::to_string(ntohs(addr.sin_port));
  asio::io_context io;
  LinkOptions o;
  o.connect_timeout = std::chrono::milliseconds(300);
  std::vector<std::unique_ptr<Link>> fillers;
  std::error_code ec;
  std::string why;
  // The first connections fill the queue; one of the next few must time out.
  for (int i = 0; i < 4 && !ec; ++i) {
    auto l = open_link(io, spec, o, ec, why);
    if (l) fillers.push_back(std::move(l));
  }
  ::close(fd);
  if (!ec) GTEST_SKIP() << "this kernel answered every connect to a full backlog";
  EXPECT_EQ(ec, std::errc::timed_out);
  EXPECT_EQ(why, "tcp 127.0.0.1:" + std::to_string(ntohs(addr.sin_port)) +
                     ": no connection within 300 ms");
}

TEST(TcpResolve, UnknownHostIsNamed) {
  asio::io_context io;
  std::error_code ec;
  std::string why;
  LinkOptions o;
  o.connect_timeout = std::chrono::milliseconds(3000);
  EXPECT_EQ(open_link(io, "tcp://no-such-host.invalid:5760", o, ec, why), nullptr);
  EXPECT_TRUE(ec);
  // Either the resolver answers (no such host) or, on a machine without DNS, the deadline.
  EXPECT_THAT(why, AnyOf(StartsWith("tcp no-such-host.invalid:5760: cannot resolve "
                                    "'no-such-host.invalid': "),
                         StartsWith("tcp no-such-host.invalid:5760: no connection within")));
}

// ---- RFCOMM ---------------------------------------------------------------------------------

TEST(Rfcomm, AddressParsingAndKernelByteOrder) {
  const auto mac = parse_bdaddr("AA:BB:CC:DD:EE:ff");
  ASSERT_TRUE(mac);
  EXPECT_EQ(*mac, (std::array<std::uint8_t, 6>{0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF}));
  EXPECT_EQ(format_bdaddr(*mac), "AA:BB:CC:DD:EE:FF");
  // bdaddr_t is little-endian: the last printed octet comes first.
  const detail::SockaddrRc sa = detail::make_sockaddr_rc(*mac, 5);
  EXPECT_EQ(sa.rc_family, 31);
  const std::uint8_t expected[6] = {0xFF, 0xEE, 0xDD, 0xCC, 0xBB, 0xAA};
  EXPECT_TRUE(std::equal(std::begin(sa.rc_bdaddr.b), std::end(sa.rc_bdaddr.b), expected));
  EXPECT_EQ(sa.rc_channel, 5);
  for (const char* bad : {"", "AA:BB:CC:DD:EE", "AA:BB:CC:DD:EE:FG", "AA-BB-CC-DD-EE-FF",
                          "AAA:BB:CC:DD:EE:F", " AA:BB:CC:DD:EE:F"}) {
    EXPECT_FALSE(parse_bdaddr(bad)) << bad;
  }
}

TEST(Rfcomm, OnThisKernelFailsClearly) {
  asio::io_context io;
  std::error_code ec;
  std::string why;
  LinkOptions o;
  o.connect_timeout = std::chrono::milliseconds(2000);
  auto link = open_link(io, "rfcomm://00:11:22:33:44:55/3", o, ec, why);
  if (link) GTEST_SKIP() << "a Bluetooth device answered at 00:11:22:33:44:55";
  EXPECT_TRUE(ec);
  EXPECT_THAT(why, StartsWith("rfcomm 00:11:22:33:44:55/3: "));
  if (ec == std::errc::address_family_not_supported || ec == std::errc::protocol_not_supported) {
    EXPECT_THAT(why, HasSubstr("this kernel has no Bluetooth RFCOMM sockets (socket(AF_BLUETOOTH, "
                               "SOCK_STREAM, BTPROTO_RFCOMM): "));
  } else {
    // A kernel with Bluetooth: a connect error or the deadline, both named.
    EXPECT_THAT(why, AnyOf(HasSubstr("cannot connect: "), HasSubstr("no connection within")));
  }

  // The asynchronous open says the same, from the io_context.
  bool done = false;
  async_open_link(io, "rfcomm://00:11:22:33:44:55/3", o,
                  [&](std::error_code e, std::string w, std::unique_ptr<Link> l) {
                    EXPECT_EQ(e, ec);
                    EXPECT_EQ(l, nullptr);
                    EXPECT_THAT(w, StartsWith("rfcomm 00:11:22:33:44:55/3: "));
                    done = true;
                  });
  EXPECT_FALSE(done);
  EXPECT_TRUE(run_until(io, [&] { return done; }));
}

}  // namespace
}  // namespace ground::io
