// TCP client and listener.
#include "ground/io/tcp.hpp"

#include <sys/socket.h>

#include <cerrno>
#include <utility>

#include <fmt/format.h>

#include "ground/error.hpp"
#include "stream_link.hpp"

namespace ground::io {

namespace {

using tcp = asio::ip::tcp;

std::string host_port(const std::string& host, std::uint16_t port) {
  return host.find(':') != std::string::npos ? fmt::format("[{}]:{}", host, port)
                                             : fmt::format("{}:{}", host, port);
}

std::string endpoint_text(const tcp::endpoint& ep) {
  return host_port(ep.address().to_string(), ep.port());
}

// One connection attempt: resolve, connect to each address in turn, all under one deadline.
struct Connect : std::enable_shared_from_this<Connect> {
  Connect(asio::io_context& io, std::string h, std::uint16_t p, detail::ConnectHandler cb)
      : resolver(io), socket(io), timer(io), host(std::move(h)), port(p), handler(std::move(cb)) {}

  tcp::resolver resolver;
  tcp::socket socket;
  asio::steady_timer timer;
  std::string host;
  std::uint16_t port;
  detail::ConnectHandler handler;
  std::chrono::milliseconds timeout{};
  bool timed_out = false;
  bool done = false;

  std::string name() const { return "tcp " + host_port(host, port); }

  void start(std::chrono::milliseconds t) {
    timeout = t;
    auto self = shared_from_this();
    timer.expires_after(timeout);
    timer.async_wait([self](const boost::system::error_code& ec) {
      if (ec || self->done) return;
      self->timed_out = true;
      self->resolver.cancel();
      boost::system::error_code ignored;
      self->socket.close(ignored);
    });
    resolver.async_resolve(
        host, std::to_string(port), tcp::resolver::numeric_service,
        [self](const boost::system::error_code& ec, tcp::resolver::results_type results) {
          if (ec) return self->fail_resolve(ec);
          asio::async_connect(self->socket, results,
                              [self](const boost::system::error_code& cec, const tcp::endpoint&) {
                                self->connected(cec);
                              });
        });
  }

  void fail_resolve(const boost::system::error_code& ec) {
    if (timed_out) return finish_timeout();
    finish(detail::to_std_error(ec),
           fmt::format("{}: cannot resolve '{}': {}", name(), host, ec.message()), {});
  }

  void finish_timeout() {
    finish(std::make_error_code(std::errc::timed_out),
           fmt::format("{}: no connection within {} ms", name(), timeout.count()), {});
  }

  void connected(const boost::system::error_code& bec) {
    if (timed_out) return finish_timeout();
    const std::error_code ec = detail::to_std_error(bec);
    if (ec == std::errc::connection_refused) {
      return finish(ec,
                    fmt::format("{}: connection refused (nothing is listening there; for the "
                                "emulator: ground emu --listen tcp://{})",
                                name(), host_port(host, port)),
                    {});
    }
    if (ec) {
      return finish(ec, fmt::format("{}: cannot connect: {}", name(), ec.message()), {});
    }
    boost::system::error_code ignored;
    socket.set_option(tcp::no_delay(true), ignored);
    finish({}, {}, UniqueFd(socket.release(ignored)));
  }

  void finish(std::error_code ec, std::string why, UniqueFd fd) {
    if (done) return;
    done = true;
    timer.cancel();
    handler(ec, std::move(why), std::move(fd));
  }
};

void async_connect_fd(asio::io_context& io, const std::string& host, std::uint16_t port,
                      std::chrono::milliseconds timeout, detail::ConnectHandler handler) {
  std::make_shared<Connect>(io, host, port, std::move(handler))->start(timeout);
}

// Binds a connected fd to io as a tcp::socket of the right family.
std::unique_ptr<Link> wrap_fd(asio::io_context& io, UniqueFd fd, std::string description) {
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  ::getsockname(fd.get(), reinterpret_cast<sockaddr*>(&addr), &len);
  tcp::socket s(io);
  boost::system::error_code ignored;
  s.assign(addr.ss_family == AF_INET6 ? tcp::v6() : tcp::v4(), fd.release(), ignored);
  return make_tcp_link(std::move(s), std::move(description));
}

}  // namespace

std::unique_ptr<Link> make_tcp_link(tcp::socket socket, std::string description) {
  boost::system::error_code ignored;
  socket.set_option(tcp::no_delay(true), ignored);
  socket.non_blocking(true, ignored);
  return std::make_unique<detail::StreamLink<tcp::socket>>(std::move(socket),
                                                           std::move(description));
}

std::unique_ptr<Link> open_tcp(asio::io_context& io, const std::string& host, std::uint16_t port,
                               const LinkOptions& options, std::error_code& ec, std::string& why) {
  UniqueFd fd = detail::run_private(
      [&](asio::io_context& priv, detail::ConnectHandler h) {
        async_connect_fd(priv, host, port, options.connect_timeout, std::move(h));
      },
      ec, why);
  if (ec) return nullptr;
  return wrap_fd(io, std::move(fd), "tcp " + host_port(host, port));
}

void async_open_tcp(asio::io_context& io, const std::string& host, std::uint16_t port,
                    const LinkOptions& options, OpenHandler handler) {
  async_connect_fd(io, host, port, options.connect_timeout,
                   [&io, handler = std::move(handler), desc = "tcp " + host_port(host, port)](
                       std::error_code ec, std::string why, UniqueFd fd) {
                     if (ec) return handler(ec, std::move(why), nullptr);
                     handler({}, {}, wrap_fd(io, std::move(fd), desc));
                   });
}

// ---- listening ----------------------------------------------------------------------------------

ListenSpec parse_listen_spec(std::string_view spec, const ListenOptions& options) {
  constexpr std::string_view kScheme = "tcp://";
  if (spec.substr(0, kScheme.size()) != kScheme) {
    throw ConfigError(fmt::format(
        "listen address '{}': expected tcp://HOST:PORT, e.g. tcp://127.0.0.1:5760", spec));
  }
  auto [host, port] = detail::parse_host_port(spec, spec.substr(kScheme.size()), 0);
  if (options.allow_non_loopback) return {std::move(host), port};
  if (host == "localhost") return {std::move(host), port};
  boost::system::error_code ec;
  const auto addr = asio::ip::make_address(host, ec);
  if (ec || !addr.is_loopback()) {
    throw ConfigError(fmt::format(
        "listen address '{}': {} is not a loopback address; the emulator would be reachable "
        "from the network. Use 127.0.0.1, or allow it explicitly (--allow-remote)",
        spec, host));
  }
  return {std::move(host), port};
}

struct TcpAcceptor::State {
  explicit State(asio::io_context& c) : io(c), acceptor(c) {}
  asio::io_context& io;
  tcp::acceptor acceptor;
  bool destroyed = false;
};

TcpAcceptor::TcpAcceptor(std::shared_ptr<State> state, std::uint16_t port, std::string host)
    : state_(std::move(state)), port_(port), host_(std::move(host)) {}

TcpAcceptor::~TcpAcceptor() {
  state_->destroyed = true;
  close();
}

std::unique_ptr<TcpAcceptor> TcpAcceptor::open(asio::io_context& io, std::string_view spec,
                                               const ListenOptions& options, std::error_code& ec,
                                               std::string& why) {
  ec.clear();
  why.clear();
  ListenSpec ls;
  try {
    ls = parse_listen_spec(spec, options);
  } catch (const ConfigError& e) {
    ec = std::make_error_code(std::errc::invalid_argument);
    why = e.what();
    return nullptr;
  }
  // Listening is set up once at start: resolving a name here (only with
  // allow_non_loopback) is a bounded, one-off wait.
  tcp::endpoint ep;
  boost::system::error_code bec;
  const std::string host = ls.host == "localhost" ? "127.0.0.1" : ls.host;
  const auto addr = asio::ip::make_address(host, bec);
  if (!bec) {
    ep = tcp::endpoint(addr, ls.port);
  } else {
    tcp::resolver resolver(io);
    const auto results =
        resolver.resolve(host, std::to_string(ls.port), tcp::resolver::numeric_service, bec);
    if (bec || results.empty()) {
      ec = detail::to_std_error(bec);
      why = fmt::format("listen {}: cannot resolve '{}': {}", spec, host, bec.message());
      return nullptr;
    }
    ep = results.begin()->endpoint();
  }
  auto state = std::make_shared<State>(io);
  auto& a = state->acceptor;
  const auto fail = [&](const char* what) -> std::unique_ptr<TcpAcceptor> {
    ec = detail::to_std_error(bec);
    why = ec == std::errc::address_in_use
              ? fmt::format("listen {}: address in use (another program listens on port {})", spec,
                            ls.port)
              : fmt::format("listen {}: {}: {}", spec, what, ec.message());
    return nullptr;
  };
  if (a.open(ep.protocol(), bec)) return fail("cannot create socket");
  if (a.set_option(tcp::acceptor::reuse_address(true), bec)) return fail("cannot set SO_REUSEADDR");
  if (a.bind(ep, bec)) return fail("cannot bind");
  if (a.listen(asio::socket_base::max_listen_connections, bec)) return fail("cannot listen");
  const auto bound = a.local_endpoint(bec);
  if (bec) return fail("cannot read the bound address");
  return std::unique_ptr<TcpAcceptor>(
      new TcpAcceptor(std::move(state), bound.port(), bound.address().to_string()));
}

void TcpAcceptor::async_accept(AcceptHandler handler) {
  auto st = state_;
  st->acceptor.async_accept([st, h = std::move(handler)](const boost::system::error_code& bec,
                                                         tcp::socket s) {
    if (st->destroyed) return;
    if (bec) return h(detail::to_std_error(bec), nullptr);
    boost::system::error_code ignored;
    const auto local = s.local_endpoint(ignored);
    const auto peer = s.remote_endpoint(ignored);
    h({}, make_tcp_link(std::move(s),
                        fmt::format("tcp {} from {}", endpoint_text(local), endpoint_text(peer))));
  });
}

void TcpAcceptor::close() {
  boost::system::error_code ignored;
  state_->acceptor.close(ignored);
}

std::string TcpAcceptor::description() const {
  return "tcp listen " + host_port(host_, port_);
}

}  // namespace ground::io
