// BlueZ RFCOMM client sockets through an Asio generic stream socket.
#include "ground/io/rfcomm.hpp"

#include <cctype>
#include <cerrno>
#include <utility>

#include <fmt/format.h>

#include "stream_link.hpp"

namespace ground::io {

namespace {

using generic_stream = asio::generic::stream_protocol;

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

generic_stream rfcomm_protocol() {
  return generic_stream(detail::kAfBluetooth, detail::kBtProtoRfcomm);
}

std::string name_of(const std::array<std::uint8_t, 6>& mac, std::uint8_t channel) {
  return fmt::format("rfcomm {}/{}", format_bdaddr(mac), channel);
}

struct Connect : std::enable_shared_from_this<Connect> {
  Connect(asio::io_context& io, const std::array<std::uint8_t, 6>& m, std::uint8_t ch,
          detail::ConnectHandler cb)
      : socket(io), timer(io), mac(m), channel(ch), handler(std::move(cb)) {}

  generic_stream::socket socket;
  asio::steady_timer timer;
  std::array<std::uint8_t, 6> mac;
  std::uint8_t channel;
  detail::ConnectHandler handler;
  std::chrono::milliseconds timeout{};
  bool timed_out = false;
  bool done = false;

  void start(std::chrono::milliseconds t) {
    timeout = t;
    boost::system::error_code bec;
    socket.open(rfcomm_protocol(), bec);
    if (bec) {
      const std::error_code ec = detail::to_std_error(bec);
      if (ec == std::errc::address_family_not_supported ||
          ec == std::errc::protocol_not_supported || ec.value() == ESOCKTNOSUPPORT) {
        return post_finish(
            ec, fmt::format("{}: this kernel has no Bluetooth RFCOMM sockets (socket(AF_BLUETOOTH, "
                            "SOCK_STREAM, BTPROTO_RFCOMM): {}); load the modules (modprobe "
                            "rfcomm) on a machine with Bluetooth, or give a /dev/rfcomm* path",
                            name_of(mac, channel), ec.message()));
      }
      return post_finish(ec, fmt::format("{}: cannot create a Bluetooth socket: {}",
                                         name_of(mac, channel), ec.message()));
    }
    const detail::SockaddrRc addr = detail::make_sockaddr_rc(mac, channel);
    const generic_stream::endpoint ep(&addr, sizeof addr, detail::kBtProtoRfcomm);
    auto self = shared_from_this();
    timer.expires_after(timeout);
    timer.async_wait([self](const boost::system::error_code& ec) {
      if (ec || self->done) return;
      self->timed_out = true;
      boost::system::error_code ignored;
      self->socket.close(ignored);
    });
    socket.async_connect(ep, [self](const boost::system::error_code& ec) { self->connected(ec); });
  }

  void connected(const boost::system::error_code& bec) {
    const std::string name = name_of(mac, channel);
    if (timed_out) {
      return finish(std::make_error_code(std::errc::timed_out),
                    fmt::format("{}: no connection within {} ms (robot off or out of range?)", name,
                                timeout.count()),
                    {});
    }
    const std::error_code ec = detail::to_std_error(bec);
    if (ec) {
      std::string hint;
      switch (ec.value()) {
        case EHOSTDOWN:
          hint = " (the device does not answer: powered off, out of range, or not paired?)";
          break;
        case ECONNREFUSED:
          hint = fmt::format(" (no RFCOMM service on channel {}?)", channel);
          break;
        case EHOSTUNREACH:
        case ENETDOWN:
        case ENODEV:
          hint = " (is a local Bluetooth adapter present and powered? bluetoothctl power on)";
          break;
        case EACCES:
        case EPERM:
          hint = " (not permitted: pairing or authentication refused?)";
          break;
        default:
          break;
      }
      return finish(ec, fmt::format("{}: cannot connect: {}{}", name, ec.message(), hint), {});
    }
    boost::system::error_code ignored;
    finish({}, {}, UniqueFd(socket.release(ignored)));
  }

  void post_finish(std::error_code ec, std::string why) {
    auto self = shared_from_this();
    asio::post(socket.get_executor(), [self, ec, why = std::move(why)]() mutable {
      self->finish(ec, std::move(why), {});
    });
  }

  void finish(std::error_code ec, std::string why, UniqueFd fd) {
    if (done) return;
    done = true;
    timer.cancel();
    handler(ec, std::move(why), std::move(fd));
  }
};

void async_connect_fd(asio::io_context& io, const std::array<std::uint8_t, 6>& mac,
                      std::uint8_t channel, std::chrono::milliseconds timeout,
                      detail::ConnectHandler handler) {
  std::make_shared<Connect>(io, mac, channel, std::move(handler))->start(timeout);
}

std::unique_ptr<Link> wrap_fd(asio::io_context& io, UniqueFd fd, std::string description) {
  generic_stream::socket s(io);
  boost::system::error_code ignored;
  s.assign(rfcomm_protocol(), fd.release(), ignored);
  s.non_blocking(true, ignored);
  return std::make_unique<detail::StreamLink<generic_stream::socket>>(std::move(s),
                                                                      std::move(description));
}

}  // namespace

std::optional<std::array<std::uint8_t, 6>> parse_bdaddr(std::string_view text) {
  // Exactly "XX:XX:XX:XX:XX:XX".
  if (text.size() != 17) return std::nullopt;
  std::array<std::uint8_t, 6> out{};
  for (std::size_t i = 0; i < 6; ++i) {
    const std::size_t at = i * 3;
    if (i > 0 && text[at - 1] != ':') return std::nullopt;
    const int hi = hex_digit(text[at]);
    const int lo = hex_digit(text[at + 1]);
    if (hi < 0 || lo < 0) return std::nullopt;
    out[i] = static_cast<std::uint8_t>(hi * 16 + lo);
  }
  return out;
}

std::string format_bdaddr(const std::array<std::uint8_t, 6>& mac) {
  return fmt::format("{:02X}:{:02X}:{:02X}:{:02X}:{:02X}:{:02X}", mac[0], mac[1], mac[2], mac[3],
                     mac[4], mac[5]);
}

namespace detail {

SockaddrRc make_sockaddr_rc(const std::array<std::uint8_t, 6>& mac, std::uint8_t channel) {
  SockaddrRc a{};
  a.rc_family = static_cast<sa_family_t>(kAfBluetooth);
  for (std::size_t i = 0; i < 6; ++i) a.rc_bdaddr.b[i] = mac[5 - i];  // bdaddr_t is reversed
  a.rc_channel = channel;
  return a;
}

}  // namespace detail

std::unique_ptr<Link> open_rfcomm(asio::io_context& io, const std::array<std::uint8_t, 6>& mac,
                                  std::uint8_t channel, const LinkOptions& options,
                                  std::error_code& ec, std::string& why) {
  UniqueFd fd = detail::run_private(
      [&](asio::io_context& priv, detail::ConnectHandler h) {
        async_connect_fd(priv, mac, channel, options.connect_timeout, std::move(h));
      },
      ec, why);
  if (ec) return nullptr;
  return wrap_fd(io, std::move(fd), name_of(mac, channel));
}

void async_open_rfcomm(asio::io_context& io, const std::array<std::uint8_t, 6>& mac,
                       std::uint8_t channel, const LinkOptions& options, OpenHandler handler) {
  async_connect_fd(io, mac, channel, options.connect_timeout,
                   [&io, handler = std::move(handler), desc = name_of(mac, channel)](
                       std::error_code ec, std::string why, UniqueFd fd) {
                     if (ec) return handler(ec, std::move(why), nullptr);
                     handler({}, {}, wrap_fd(io, std::move(fd), desc));
                   });
}

}  // namespace ground::io
