// Private to ground_io: the one Link implementation over an Asio stream (a
// posix::stream_descriptor for ttys and pty masters, a tcp or generic stream socket for
// sockets), plus error-code conversion. The transports only open and configure the fd.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "ground/io/asio.hpp"
#include "ground/io/link.hpp"

namespace ground::io::detail {

// Boost.System codes to std::error_code. errno values keep their number in
// std::system_category() (Boost's own conversion wraps them in a private category, so
// `ec == std::errc::io_error` style tests would still work but category checks would not);
// asio's eof becomes LinkErrc::kEof; anything else (resolver errors) goes through Boost's
// conversion, which keeps the message.
std::error_code to_std_error(const boost::system::error_code& ec) noexcept;

// strerror-style text for an errno value: "Input/output error".
std::string errno_text(int err);

// Splits "HOST:PORT" or "[V6]:PORT" (rest: the part after "tcp://") with the port in
// min_port..65535. @throws ConfigError "port 'SPEC': ..." naming the bad part.
std::pair<std::string, std::uint16_t> parse_host_port(std::string_view spec, std::string_view rest,
                                                      unsigned min_port);

// A connected socket or open fd, before it is bound to the caller's io_context.
using ConnectHandler = std::function<void(std::error_code ec, std::string why, UniqueFd fd)>;

// Runs an asynchronous open on a private io_context until it finishes (at most its own
// timeout), for the synchronous open_* functions. Returns what the handler got.
template <class Start>
UniqueFd run_private(Start start, std::error_code& ec, std::string& why) {
  asio::io_context priv;
  UniqueFd out;
  start(priv, [&](std::error_code e, std::string w, UniqueFd fd) {
    ec = e;
    why = std::move(w);
    out = std::move(fd);
  });
  priv.run();
  return out;
}

template <class Stream>
class StreamLink final : public Link {
 public:
  StreamLink(Stream stream, std::string description)
      : state_(std::make_shared<State>(std::move(stream))), description_(std::move(description)) {}

  ~StreamLink() override {
    state_->destroyed = true;
    state_->queue.clear();
    boost::system::error_code ignored;
    state_->stream.close(ignored);
  }

  void async_read_some(std::span<std::uint8_t> buf, Handler h) override {
    auto st = state_;
    st->stream.async_read_some(
        asio::buffer(buf.data(), buf.size()),
        [st, h = std::move(h)](const boost::system::error_code& ec, std::size_t n) {
          if (st->destroyed) return;
          h(to_std_error(ec), n);
        });
  }

  void async_write(std::span<const std::uint8_t> data, Handler h) override {
    auto st = state_;
    if (st->closed) {
      asio::post(st->stream.get_executor(), [st, h = std::move(h)] {
        if (!st->destroyed) h(std::make_error_code(std::errc::bad_file_descriptor), 0);
      });
      return;
    }
    st->queue.push_back({std::vector<std::uint8_t>(data.begin(), data.end()), std::move(h)});
    if (!st->writing) start_write(st);
  }

  void close() override {
    state_->closed = true;
    boost::system::error_code ignored;
    state_->stream.close(ignored);  // pending operations complete with operation_aborted
  }

  std::string description() const override { return description_; }

  int native_handle() const noexcept override {
    return state_->stream.is_open() ? static_cast<int>(state_->stream.native_handle()) : -1;
  }

 private:
  struct Pending {
    std::vector<std::uint8_t> data;
    Handler handler;
  };
  struct State {
    explicit State(Stream s) : stream(std::move(s)) {}
    Stream stream;
    std::deque<Pending> queue;  // front() is being written while `writing`
    bool writing = false;
    bool closed = false;
    bool destroyed = false;
  };

  // Handlers capture the shared state, never `this`: Asio may run them after the link object
  // is gone (destroying it cancels, and the cancelled handlers still run).
  static void start_write(const std::shared_ptr<State>& st) {
    st->writing = true;
    auto& front = st->queue.front();
    asio::async_write(st->stream, asio::buffer(front.data),
                      [st](const boost::system::error_code& bec, std::size_t n) {
                        st->writing = false;
                        if (st->destroyed || st->queue.empty()) return;
                        Pending done = std::move(st->queue.front());
                        st->queue.pop_front();
                        const std::error_code ec = to_std_error(bec);
                        if (ec) {
                          // The stream is broken: everything queued behind fails the same way.
                          std::deque<Pending> rest;
                          rest.swap(st->queue);
                          done.handler(ec, n);
                          for (auto& p : rest) {
                            if (st->destroyed) return;
                            p.handler(ec, 0);
                          }
                          return;
                        }
                        // Start the next write before calling out, so a handler that writes
                        // again only queues behind it.
                        if (!st->queue.empty()) start_write(st);
                        done.handler(ec, n);
                      });
  }

  std::shared_ptr<State> state_;
  std::string description_;
};

}  // namespace ground::io::detail
