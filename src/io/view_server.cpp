#include "ground/io/view_server.hpp"

#include <random>

#include <fmt/core.h>

// Beast includes Asio itself: the project's wrapper first (its <utility> fix, see asio.hpp).
#include "ground/io/asio.hpp"

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

namespace ground::io {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

std::string str(beast::string_view v) {
  return std::string(v.data(), v.size());
}

// [B] SO_SNDBUF of a WebSocket (Linux doubles it): a browser that stops reading has at most
// this much and one update waiting for it, and is found behind within seconds.
constexpr int kSendBuffer = 16 * 1024;

}  // namespace

struct ViewServer::State : std::enable_shared_from_this<ViewServer::State> {
  struct Client : std::enable_shared_from_this<Client> {
    explicit Client(beast::tcp_stream&& stream) : ws(std::move(stream)) {}
    websocket::stream<beast::tcp_stream> ws;
    beast::flat_buffer in;
    std::string out;  // the message being written (at most one in flight)
    bool writing = false;
    bool closed = false;
    std::chrono::steady_clock::time_point write_started;
    LiveFeed::Cursor cursor;
  };

  State(asio::io_context& io_, LiveFeed& feed_, std::string_view page_, ViewOptions opt_)
      : io(io_), feed(feed_), page(page_), opt(std::move(opt_)), acceptor(io_), tick(io_) {}

  asio::io_context& io;
  LiveFeed& feed;
  std::string_view page;
  ViewOptions opt;
  tcp::acceptor acceptor;
  asio::steady_timer tick;
  std::string token;
  std::uint16_t port = 0;
  std::vector<std::string> hosts;  // Host values this server answers to
  std::vector<std::shared_ptr<Client>> clients;
  std::function<void()> before_update;
  std::function<void(const ViewCommand&)> on_command;
  std::function<void(const std::string&)> on_warning;
  asio::steady_timer finish_guard{io};
  bool finishing = false;
  bool stopped = false;
  std::uint64_t updates = 0;

  void warn(const std::string& text) {
    if (on_warning) on_warning(text);
  }

  void accept() {
    acceptor.async_accept(
        [self = shared_from_this()](boost::system::error_code ec, tcp::socket socket) {
          if (ec || self->stopped) return;
          self->serve_http(beast::tcp_stream(std::move(socket)));
          self->accept();
        });
  }

  // One request per connection: the page (then closed) or the WebSocket upgrade.
  void serve_http(beast::tcp_stream stream) {
    struct Conn {
      beast::tcp_stream stream;
      beast::flat_buffer buf;
      http::request<http::string_body> req;
      http::response<http::string_body> res;
    };
    auto conn = std::make_shared<Conn>(Conn{std::move(stream), {}, {}, {}});
    conn->stream.expires_after(std::chrono::seconds(10));
    http::async_read(
        conn->stream, conn->buf, conn->req,
        [self = shared_from_this(), conn](boost::system::error_code ec, std::size_t) {
          if (ec || self->stopped) return;
          const auto& req = conn->req;
          const std::string host = str(req[http::field::host]);
          const std::string origin = str(req[http::field::origin]);
          const std::string target = str(req.target());
          const std::string method = str(req.method_string());
          const ViewRoute route = route_view_request(
              {method, target, host, origin, websocket::is_upgrade(req)}, self->token, self->hosts);
          if (route == ViewRoute::kSocket) {
            if (self->clients.size() >= self->opt.max_clients || self->finishing) {
              self->respond(conn, http::status::service_unavailable, "too many viewers\n",
                            "text/plain");
              return;
            }
            conn->stream.expires_never();
            boost::system::error_code ignored;
            conn->stream.socket().set_option(asio::socket_base::send_buffer_size(kSendBuffer),
                                             ignored);
            auto client = std::make_shared<Client>(std::move(conn->stream));
            client->ws.set_option(
                websocket::stream_base::timeout::suggested(beast::role_type::server));
            client->ws.async_accept(conn->req, [self, client, conn](boost::system::error_code aec) {
              if (aec || self->stopped) return;
              client->ws.text(true);
              self->clients.push_back(client);
              self->read(client);
              self->send(client);  // the full update at once
            });
            return;
          }
          switch (route) {
            case ViewRoute::kPage:
              self->respond(conn, http::status::ok, std::string(self->page),
                            "text/html; charset=utf-8");
              break;
            case ViewRoute::kForbidden:
              self->respond(conn, http::status::forbidden,
                            "forbidden: this page needs the run's token (the URL `ground` "
                            "printed) and a local Host\n",
                            "text/plain");
              break;
            case ViewRoute::kBadMethod:
              self->respond(conn, http::status::method_not_allowed, "GET only\n", "text/plain");
              break;
            default:
              self->respond(conn, http::status::not_found, "not found\n", "text/plain");
              break;
          }
        });
  }

  template <class Conn>
  void respond(const std::shared_ptr<Conn>& conn, http::status status, std::string body,
               const char* type) {
    auto& res = conn->res;
    res = http::response<http::string_body>(status, conn->req.version());
    res.set(http::field::server, "ground");
    res.set(http::field::content_type, type);
    res.set(http::field::cache_control, "no-store");
    // The page may only be shown by itself (no frames of other pages around its buttons) and
    // fetch nothing from anywhere.
    res.set("X-Frame-Options", "DENY");
    res.set("Content-Security-Policy",
            "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; "
            "img-src data:; connect-src 'self'; frame-ancestors 'none'");
    res.keep_alive(false);
    res.body() = std::move(body);
    res.prepare_payload();
    http::async_write(conn->stream, res, [conn](boost::system::error_code, std::size_t) {
      boost::system::error_code ignored;
      conn->stream.socket().shutdown(tcp::socket::shutdown_both, ignored);
      conn->stream.close();
    });
  }

  void read(const std::shared_ptr<Client>& c) {
    c->ws.async_read(c->in,
                     [self = shared_from_this(), c](boost::system::error_code ec, std::size_t) {
                       if (ec) {
                         self->drop(c);
                         return;
                       }
                       const std::string text = beast::buffers_to_string(c->in.data());
                       c->in.consume(c->in.size());
                       std::string why;
                       if (const auto cmd = parse_view_command(text, self->token, why)) {
                         if (self->on_command && !self->finishing) self->on_command(*cmd);
                       } else {
                         self->warn(fmt::format("live view: command refused: {}", why));
                       }
                       if (!self->stopped) self->read(c);
                     });
  }

  void send(const std::shared_ptr<Client>& c) {
    if (c->writing || c->closed) return;
    c->out = feed.update(c->cursor);
    if (c->out.empty()) return;
    c->writing = true;
    c->write_started = std::chrono::steady_clock::now();
    ++updates;
    c->ws.async_write(asio::buffer(c->out),
                      [self = shared_from_this(), c](boost::system::error_code ec, std::size_t) {
                        c->writing = false;
                        if (ec) {
                          self->drop(c);
                          return;
                        }
                        if (self->finishing) self->close(c);
                      });
  }

  void close(const std::shared_ptr<Client>& c) {
    if (c->closed) return;
    c->closed = true;
    c->ws.async_close(websocket::close_code::normal,
                      [self = shared_from_this(), c](boost::system::error_code) { self->drop(c); });
  }

  void drop(const std::shared_ptr<Client>& c) {
    c->closed = true;
    boost::system::error_code ignored;
    beast::get_lowest_layer(c->ws).socket().close(ignored);
    std::erase(clients, c);
    if (finishing && clients.empty()) finish_guard.cancel();
  }

  void on_tick() {
    if (stopped) return;
    if (before_update) before_update();
    const auto now = std::chrono::steady_clock::now();
    for (const auto& c : std::vector(clients)) {
      if (c->writing && now - c->write_started > opt.stall_limit) {
        warn(fmt::format(
            "live view: a viewer's update was not taken for {} ms: disconnected",
            std::chrono::duration_cast<std::chrono::milliseconds>(now - c->write_started).count()));
        drop(c);
        continue;
      }
      send(c);
    }
    arm_tick();
  }

  void arm_tick() {
    tick.expires_after(std::chrono::microseconds(kMinUpdateInterval_us));
    tick.async_wait([self = shared_from_this()](boost::system::error_code ec) {
      if (!ec) self->on_tick();
    });
  }
};

std::unique_ptr<ViewServer> ViewServer::open(asio::io_context& io, LiveFeed& feed,
                                             std::string_view page, const ViewOptions& options,
                                             std::error_code& ec, std::string& why) {
  boost::system::error_code bec;
  const asio::ip::address addr = asio::ip::make_address(options.bind, bec);
  if (bec) {
    ec = std::make_error_code(std::errc::invalid_argument);
    why = fmt::format("--view-bind {}: not an IP address", options.bind);
    return nullptr;
  }
  auto state = std::make_shared<State>(io, feed, page, options);
  const tcp::endpoint ep(addr, options.port);
  auto fail = [&](const char* what) -> std::unique_ptr<ViewServer> {
    ec = std::error_code(bec.value(), std::system_category());
    why = fmt::format("live view: cannot {} {}:{}: {}", what, options.bind, options.port,
                      bec.message());
    return nullptr;
  };
  state->acceptor.open(ep.protocol(), bec);
  if (bec) return fail("open");
  state->acceptor.set_option(tcp::acceptor::reuse_address(true), bec);
  if (bec) return fail("open");
  state->acceptor.bind(ep, bec);
  if (bec) return fail("listen on");
  state->acceptor.listen(asio::socket_base::max_listen_connections, bec);
  if (bec) return fail("listen on");
  state->port = state->acceptor.local_endpoint().port();
  state->token = random_token();
  const std::string bind_host =
      addr.is_v6() ? fmt::format("[{}]", addr.to_string()) : addr.to_string();
  state->hosts = {fmt::format("{}:{}", bind_host, state->port)};
  if (addr.is_loopback()) {
    for (const char* h : {"127.0.0.1", "localhost", "[::1]"}) {
      std::string s = fmt::format("{}:{}", h, state->port);
      if (s != state->hosts.front()) state->hosts.push_back(std::move(s));
    }
  }
  return std::unique_ptr<ViewServer>(new ViewServer(std::move(state)));
}

ViewServer::ViewServer(std::shared_ptr<State> state) : state_(std::move(state)) {}

ViewServer::~ViewServer() {
  state_->stopped = true;
  state_->before_update = nullptr;
  state_->on_command = nullptr;
  state_->on_warning = nullptr;
  boost::system::error_code ignored;
  state_->acceptor.close(ignored);
  state_->tick.cancel();
  state_->finish_guard.cancel();
  for (const auto& c : std::vector(state_->clients)) state_->drop(c);
}

std::uint16_t ViewServer::port() const {
  return state_->port;
}
const std::string& ViewServer::token() const {
  return state_->token;
}

std::string ViewServer::url() const {
  return fmt::format("http://{}/?token={}", state_->hosts.front(), state_->token);
}

void ViewServer::start() {
  state_->before_update = [this] {
    if (before_update) before_update();
  };
  state_->on_command = [this](const ViewCommand& c) {
    if (on_command) on_command(c);
  };
  state_->on_warning = [this](const std::string& w) {
    if (on_warning) on_warning(w);
  };
  state_->accept();
  state_->arm_tick();
}

void ViewServer::finish() {
  State& s = *state_;
  if (s.finishing) return;
  s.finishing = true;
  boost::system::error_code ignored;
  s.acceptor.close(ignored);
  s.tick.cancel();
  if (s.before_update) s.before_update();
  for (const auto& c : std::vector(s.clients)) {
    if (c->writing) continue;  // closed when that write completes
    s.send(c);
    if (!c->writing) s.close(c);
  }
  if (s.clients.empty()) {
    s.stopped = true;
    return;
  }
  // A client that does not take its last update in time is cut off.
  s.finish_guard.expires_after(s.opt.stall_limit);
  s.finish_guard.async_wait([st = state_](boost::system::error_code) {
    st->stopped = true;
    for (const auto& c : std::vector(st->clients)) st->drop(c);
  });
}

std::size_t ViewServer::clients() const {
  return state_->clients.size();
}
std::uint64_t ViewServer::updates_sent() const {
  return state_->updates;
}

std::string random_token() {
  std::random_device rd;
  std::string t;
  for (int i = 0; i < 4; ++i) t += fmt::format("{:08x}", static_cast<std::uint32_t>(rd()));
  return t;
}

}  // namespace ground::io
