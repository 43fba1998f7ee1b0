// PacedLink: serial wire timing on top of any link (see paced.hpp for the model).
#include "ground/io/paced.hpp"

#include <algorithm>
#include <array>
#include <deque>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "ground/error.hpp"

namespace ground::io {

namespace {

using Clock = std::chrono::steady_clock;
using ns = std::chrono::nanoseconds;

// One direction of the line. Byte k (1-based) since t0 is done at t0 + k * bits / baud;
// t0 is moved forward by whole seconds' worth of bytes so the integer products stay small.
struct Line {
  Clock::time_point t0{};
  std::uint64_t n = 0;  // bytes scheduled since t0

  // [ns] wire time of k bytes at baud: exact, k * bits * 1e9 / baud rounded down.
  static ns span_of(std::uint64_t k, unsigned baud, unsigned bits) {
    return ns(static_cast<std::int64_t>(k * bits * 1'000'000'000ULL / baud));
  }
  Clock::time_point done_at(std::uint64_t k, unsigned baud, unsigned bits) const {
    return t0 + span_of(k, baud, bits);
  }
  // Bytes whose last bit has arrived by `now`, counted from t0.
  std::uint64_t done_by(Clock::time_point now, unsigned baud, unsigned bits) const {
    if (now <= t0) return 0;
    // Clamp: a stall of more than 1000 s must not overflow the product below.
    const auto elapsed = std::min<std::int64_t>((now - t0).count(), 1'000'000'000'000LL);
    return static_cast<std::uint64_t>(elapsed) * baud / (bits * 1'000'000'000ULL);
  }
  // If the line has gone quiet, starts a new burst at now; `waiting` bytes already on the
  // line but not yet handed on are kept as done by now.
  void restart_if_idle(Clock::time_point now, std::uint64_t waiting, unsigned baud, unsigned bits) {
    if (now > done_at(n, baud, bits)) {
      t0 = now - span_of(waiting, baud, bits);
      n = waiting;
    }
  }
  // Keeps n < baud: baud bytes take exactly bits seconds.
  void rebase(std::uint64_t& consumed, unsigned baud, unsigned bits) {
    while (consumed >= baud) {
      consumed -= baud;
      n -= baud;
      t0 += std::chrono::seconds(bits);
    }
  }
};

struct TxItem {
  std::vector<std::uint8_t> data;
  std::size_t released = 0;
  Link::Handler handler;
};

}  // namespace

struct PacedLink::State : std::enable_shared_from_this<PacedLink::State> {
  State(asio::io_context& c, std::unique_ptr<Link> in, unsigned b, PaceOptions o)
      : io(c), inner(std::move(in)), baud(b), options(o), tx_timer(c), rx_timer(c) {
    const auto byte_ns = Line::span_of(1, baud, options.bits_per_byte).count();
    const auto q = std::chrono::duration_cast<ns>(options.quantum).count();
    batch = static_cast<std::uint64_t>(std::max<std::int64_t>(1, byte_ns > 0 ? q / byte_ns : 1));
  }

  asio::io_context& io;
  std::unique_ptr<Link> inner;
  unsigned baud;
  PaceOptions options;
  std::uint64_t batch = 1;  // bytes per release, from the quantum
  bool closed = false;
  bool destroyed = false;

  // ---- transmit ----
  asio::steady_timer tx_timer;
  bool tx_timer_armed = false;
  bool tx_in_flight = false;
  Line tx;
  std::deque<TxItem> tx_queue;

  // ---- receive (pace_reads) ----
  asio::steady_timer rx_timer;
  bool rx_timer_armed = false;
  bool rx_inner_pending = false;
  Line rx;
  std::deque<std::uint8_t> rx_buf;  // read from inner, not yet handed out
  std::error_code rx_error;         // reported once rx_buf is drained
  std::array<std::uint8_t, 4096> rx_chunk{};
  std::span<std::uint8_t> user_buf;
  Handler user_read;
  static constexpr std::size_t kRxLimit = 64 * 1024;

  unsigned bits() const { return options.bits_per_byte; }

  void post(Handler h, std::error_code ec, std::size_t n) {
    asio::post(io, [self = shared_from_this(), h = std::move(h), ec, n] {
      if (!self->destroyed) h(ec, n);
    });
  }

  // ---- transmit ----

  void pump_tx() {
    if (closed || tx_in_flight || tx_timer_armed || tx_queue.empty()) return;
    TxItem& front = tx_queue.front();
    const std::uint64_t remaining = front.data.size() - front.released;
    if (remaining == 0) {  // a zero-length write
      Handler h = std::move(front.handler);
      tx_queue.pop_front();
      post(std::move(h), {}, 0);
      return pump_tx();
    }
    const auto now = Clock::now();
    const std::uint64_t done = tx.done_by(now, baud, bits());
    const std::uint64_t ready = done > tx.n ? std::min(done - tx.n, remaining) : 0;
    const std::uint64_t want = std::min(remaining, batch);
    if (ready < want) {
      tx_timer_armed = true;
      tx_timer.expires_at(tx.done_at(tx.n + want, baud, bits()));
      tx_timer.async_wait([self = shared_from_this()](const boost::system::error_code&) {
        self->tx_timer_armed = false;
        if (!self->destroyed) self->pump_tx();
      });
      return;
    }
    tx_in_flight = true;
    const auto chunk = std::span<const std::uint8_t>(front.data).subspan(front.released, ready);
    tx.n += ready;
    inner->async_write(chunk, [self = shared_from_this(), ready](std::error_code ec, std::size_t) {
      self->tx_in_flight = false;
      if (self->destroyed || self->closed) return;
      if (ec) return self->fail_tx(ec);
      TxItem& item = self->tx_queue.front();
      item.released += ready;
      std::uint64_t consumed = self->tx.n;
      self->tx.rebase(consumed, self->baud, self->bits());
      if (item.released == item.data.size()) {
        Handler h = std::move(item.handler);
        const std::size_t size = item.data.size();
        self->tx_queue.pop_front();
        self->post(std::move(h), {}, size);
      }
      self->pump_tx();
    });
  }

  void fail_tx(std::error_code ec) {
    std::deque<TxItem> items;
    items.swap(tx_queue);
    for (auto& item : items) post(std::move(item.handler), ec, item.released);
  }

  // ---- receive ----

  void start_inner_read() {
    if (closed || rx_inner_pending || rx_error || rx_buf.size() >= kRxLimit) return;
    rx_inner_pending = true;
    inner->async_read_some(
        rx_chunk, [self = shared_from_this()](std::error_code ec, std::size_t n) {
          self->rx_inner_pending = false;
          if (self->destroyed || self->closed) return;
          if (n > 0) {
            const auto now = Clock::now();
            self->rx.restart_if_idle(now, self->rx_buf.size(), self->baud, self->bits());
            self->rx_buf.insert(self->rx_buf.end(), self->rx_chunk.begin(),
                                self->rx_chunk.begin() + static_cast<std::ptrdiff_t>(n));
            self->rx.n += n;
          }
          if (ec) self->rx_error = ec;
          self->deliver();
          self->start_inner_read();
        });
  }

  // Hands bytes whose wire time has passed to the pending user read.
  void deliver() {
    if (!user_read || rx_timer_armed) return;
    if (rx_buf.empty()) {
      if (rx_error) post(std::exchange(user_read, nullptr), rx_error, 0);
      return;
    }
    const auto now = Clock::now();
    const std::uint64_t handed = rx.n - rx_buf.size();  // handed out since rx.t0
    const std::uint64_t done = rx.done_by(now, baud, bits());
    const std::uint64_t ready =
        done > handed ? std::min<std::uint64_t>(done - handed, rx_buf.size()) : 0;
    const std::uint64_t want = std::min<std::uint64_t>({rx_buf.size(), user_buf.size(), batch});
    if (ready < want) {
      rx_timer_armed = true;
      rx_timer.expires_at(rx.done_at(handed + want, baud, bits()));
      rx_timer.async_wait([self = shared_from_this()](const boost::system::error_code&) {
        self->rx_timer_armed = false;
        if (!self->destroyed && !self->closed) self->deliver();
      });
      return;
    }
    const std::size_t n = std::min<std::size_t>(ready, user_buf.size());
    std::copy_n(rx_buf.begin(), n, user_buf.begin());
    rx_buf.erase(rx_buf.begin(), rx_buf.begin() + static_cast<std::ptrdiff_t>(n));
    std::uint64_t consumed = rx.n - rx_buf.size();
    rx.rebase(consumed, baud, bits());
    post(std::exchange(user_read, nullptr), {}, n);
    start_inner_read();
  }

  void shut(bool call_handlers) {
    closed = true;
    tx_timer.cancel();
    rx_timer.cancel();
    const auto cancelled = std::make_error_code(std::errc::operation_canceled);
    if (call_handlers) {
      fail_tx(cancelled);
      if (user_read) post(std::exchange(user_read, nullptr), cancelled, 0);
    } else {
      tx_queue.clear();
      user_read = nullptr;
    }
    inner->close();
  }
};

PacedLink::PacedLink(asio::io_context& io, std::unique_ptr<Link> inner, unsigned baud,
                     PaceOptions options) {
  if (!inner) throw ConfigError("PacedLink: no inner link");
  if (baud == 0)
    throw ConfigError("PacedLink: baud 0 is not a rate; use a positive rate, e.g. 115200");
  if (options.bits_per_byte < 1 || options.bits_per_byte > 64) {
    throw ConfigError(
        fmt::format("PacedLink: bits_per_byte {} is not in 1..64", options.bits_per_byte));
  }
  if (options.quantum.count() < 0) {
    throw ConfigError(fmt::format("PacedLink: quantum {} us is negative", options.quantum.count()));
  }
  state_ = std::make_shared<State>(io, std::move(inner), baud, options);
}

PacedLink::~PacedLink() {
  state_->destroyed = true;
  state_->shut(false);
}

void PacedLink::async_read_some(std::span<std::uint8_t> buf, Handler h) {
  auto& st = *state_;
  if (!st.options.pace_reads) return st.inner->async_read_some(buf, std::move(h));
  if (st.closed)
    return st.post(std::move(h), std::make_error_code(std::errc::bad_file_descriptor), 0);
  st.user_buf = buf;
  st.user_read = std::move(h);
  st.deliver();
  st.start_inner_read();
}

void PacedLink::async_write(std::span<const std::uint8_t> data, Handler h) {
  auto& st = *state_;
  if (st.closed)
    return st.post(std::move(h), std::make_error_code(std::errc::bad_file_descriptor), 0);
  if (st.tx_queue.empty() && !st.tx_in_flight) {
    st.tx.restart_if_idle(std::chrono::steady_clock::now(), 0, st.baud, st.bits());
  }
  st.tx_queue.push_back({std::vector<std::uint8_t>(data.begin(), data.end()), 0, std::move(h)});
  st.pump_tx();
}

void PacedLink::close() {
  if (!state_->closed) state_->shut(true);
}

std::string PacedLink::description() const {
  return fmt::format("{} paced @{}", state_->inner->description(), state_->baud);
}

int PacedLink::native_handle() const noexcept {
  return state_->inner->native_handle();
}

std::chrono::nanoseconds PacedLink::byte_time() const noexcept {
  return Line::span_of(1, state_->baud, state_->options.bits_per_byte);
}

}  // namespace ground::io
