// The live view's web server (`--view`, README "Live view"): Boost.Beast HTTP and WebSocket on
// the caller's io_context, the one that runs the session, so the view is served and fed by the
// same loop and never by another thread.
//
// GET /?token=T is the page (one self-contained HTML file given at construction); GET
// /ws?token=T upgrades to a WebSocket that receives the LiveFeed's updates and sends commands.
// Every request needs the run's token, a Host that names this server, and no foreign Origin
// (route_view_request in ground/live_feed.hpp); otherwise 403 and the connection is closed.
//
// Never waiting for a browser: every kMinUpdateInterval (40 ms, 25 a second) each client whose
// last update has been written gets one update with all that changed since (LiveFeed::update),
// so a client has at most one message in flight and nothing queued behind it. A client whose
// write has not completed within `stall_limit` is disconnected.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "ground/io/asio.hpp"
#include "ground/live_feed.hpp"

namespace ground::io {

struct ViewOptions {
  std::string bind = "127.0.0.1";  // the address to listen on (--view-bind)
  std::uint16_t port = 0;          // 0: the kernel chooses
  std::chrono::milliseconds stall_limit{3000};
  std::size_t max_clients = 8;  // more are refused (503)
};

class ViewServer {
 public:
  // Binds and listens; nullptr with ec and why set when it cannot ("address in use", a bind
  // address that is not an IP address). `page` must outlive the server.
  static std::unique_ptr<ViewServer> open(asio::io_context& io, LiveFeed& feed,
                                          std::string_view page, const ViewOptions& options,
                                          std::error_code& ec, std::string& why);
  ~ViewServer();
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;

  std::uint16_t port() const;
  const std::string& token() const;
  // http://127.0.0.1:PORT/?token=T (the bind address; "localhost" for ::1 is not used).
  std::string url() const;

  // Called before the updates of each tick (40 ms): refresh the feed (phase, link figures).
  std::function<void()> before_update;
  // A checked command from a page (token, name and values; see parse_view_command).
  std::function<void(const ViewCommand&)> on_command;
  // A refused command, a viewer disconnected for falling behind (for the diagnostics).
  std::function<void(const std::string&)> on_warning;

  // Starts accepting and ticking; returns at once.
  void start();
  // One last update to every client, then the connections close and the server stops
  // accepting: the io_context runs out of the server's work within ~`stall_limit`.
  void finish();

  std::size_t clients() const;
  std::uint64_t updates_sent() const;

  struct State;

 private:
  explicit ViewServer(std::shared_ptr<State> state);
  std::shared_ptr<State> state_;
};

// 32 hex digits from the system's random source (128 bits).
std::string random_token();

}  // namespace ground::io
