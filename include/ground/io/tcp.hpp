// TCP links: a client (tcp://HOST:PORT) and a listener for the emulator
// (`ground emu --listen tcp://127.0.0.1:PORT`).
//
// Both set TCP_NODELAY on every connection: frames are small and latency matters more than
// packet count (Nagle would hold a frame up to ~40 ms waiting for the ACK of the previous).
// Descriptions: "tcp HOST:PORT" for a client, "tcp HOST:PORT from PEER:PORT" for an accepted
// connection.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>

#include "ground/io/asio.hpp"
#include "ground/io/link.hpp"

namespace ground::io {

// Connects to host:port, resolving host (name or address literal), within
// options.connect_timeout. Errors: ECONNREFUSED "connection refused (nothing is listening
// there ...)", ETIMEDOUT "no connection within N ms", resolver errors "cannot resolve".
std::unique_ptr<Link> open_tcp(asio::io_context& io, const std::string& host, std::uint16_t port,
                               const LinkOptions& options, std::error_code& ec, std::string& why);
void async_open_tcp(asio::io_context& io, const std::string& host, std::uint16_t port,
                    const LinkOptions& options, OpenHandler handler);

// Wraps a connected socket as a Link (sets TCP_NODELAY).
std::unique_ptr<Link> make_tcp_link(asio::ip::tcp::socket socket, std::string description);

struct ListenOptions {
  // Listening on an address other than loopback makes the emulator reachable from the
  // network; it must be asked for explicitly (the emulator's --allow-remote).
  bool allow_non_loopback = false;
};

struct ListenSpec {
  std::string host;        // address literal or "localhost" (no brackets)
  std::uint16_t port = 0;  // 0: let the kernel choose (see TcpAcceptor::port())
};

// Parses "tcp://HOST:PORT" for listening (PORT 0..65535). Without allow_non_loopback, HOST
// must be a loopback address (127.0.0.0/8, ::1) or "localhost".
// @throws ConfigError, e.g. "listen address 'tcp://0.0.0.0:5760': 0.0.0.0 is not a loopback
//   address; the emulator would be reachable from the network. Use 127.0.0.1, or allow it
//   explicitly (--allow-remote)".
ListenSpec parse_listen_spec(std::string_view spec, const ListenOptions& options);

// A listening socket handing out one Link per accepted connection.
class TcpAcceptor {
 public:
  using AcceptHandler = std::function<void(std::error_code ec, std::unique_ptr<Link> link)>;

  // Binds and listens. On failure returns nullptr with ec and why set (a bad spec gives
  // std::errc::invalid_argument and the ConfigError text; EADDRINUSE "address in use").
  static std::unique_ptr<TcpAcceptor> open(asio::io_context& io, std::string_view spec,
                                           const ListenOptions& options, std::error_code& ec,
                                           std::string& why);

  TcpAcceptor(const TcpAcceptor&) = delete;
  TcpAcceptor& operator=(const TcpAcceptor&) = delete;
  ~TcpAcceptor();  // closes; a pending accept handler is dropped

  // Waits for the next connection; one accept at a time. After close(), the handler gets
  // std::errc::operation_canceled.
  void async_accept(AcceptHandler handler);
  void close();

  std::uint16_t port() const noexcept { return port_; }  // the bound port
  std::string description() const;                       // "tcp listen 127.0.0.1:5760"

 private:
  struct State;
  TcpAcceptor(std::shared_ptr<State> state, std::uint16_t port, std::string host);
  std::shared_ptr<State> state_;
  std::uint16_t port_;
  std::string host_;
};

}  // namespace ground::io
