// Pseudo-terminal pairs and the robot-end link (see pty.hpp for the EIO story).
#include "ground/io/pty.hpp"

#include <fcntl.h>
#include <stdlib.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <utility>

#include <fmt/format.h>

#include "ground/io/serial.hpp"
#include "stream_link.hpp"

namespace ground::io {

namespace {
std::error_code errno_code(int e) {
  return {e, std::system_category()};
}
constexpr std::chrono::milliseconds kHangupRetry{20};
}  // namespace

PtyPair open_pty_pair(std::error_code& ec, unsigned baud) {
  ec.clear();
  PtyPair pair;
  UniqueFd master(::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC));
  if (!master || ::grantpt(master.get()) != 0 || ::unlockpt(master.get()) != 0) {
    ec = errno_code(errno);
    return {};
  }
  char name[128] = {};
  if (::ptsname_r(master.get(), name, sizeof name) != 0) {
    ec = errno_code(errno);
    return {};
  }
  UniqueFd hold(::open(name, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC));
  if (!hold) {
    ec = errno_code(errno);
    return {};
  }
  // The slave's termios is what the line discipline applies to bytes in both directions
  // (echo, canonical mode, CR/NL): raw, or the robot would hear its own telemetry echoed.
  // The master has its own termios; raw too so that nothing is translated on our side.
  if ((ec = configure_raw_tty(hold.get(), baud))) return {};
  if ((ec = configure_raw_tty(master.get(), baud))) return {};
  const int flags = ::fcntl(master.get(), F_GETFL);
  if (flags < 0 || ::fcntl(master.get(), F_SETFL, flags | O_NONBLOCK) != 0) {
    ec = errno_code(errno);
    return {};
  }
  pair.master = std::move(master);
  pair.slave_hold = std::move(hold);
  pair.slave_path = name;
  return pair;
}

struct PtyLink::State {
  State(asio::io_context& io, std::unique_ptr<Link> in, UniqueFd h, PtyLinkOptions o)
      : retry(io), inner(std::move(in)), hold(std::move(h)), options(o) {}
  asio::steady_timer retry;
  std::unique_ptr<Link> inner;  // the master as a stream-descriptor link
  UniqueFd hold;
  PtyLinkOptions options;
  std::uint64_t dropped = 0;
  bool closed = false;
  bool destroyed = false;
};

PtyLink::PtyLink(asio::io_context& io, PtyPair pair, PtyLinkOptions options)
    : slave_path_(pair.slave_path) {
  auto inner = make_fd_link(io, std::move(pair.master), "pty " + slave_path_);
  state_ = std::make_shared<State>(io, std::move(inner), std::move(pair.slave_hold), options);
}

PtyLink::~PtyLink() {
  state_->destroyed = true;
  state_->retry.cancel();
  state_->inner->close();
}

void PtyLink::async_read_some(std::span<std::uint8_t> buf, Handler h) {
  read_with_retry(state_, buf, std::move(h));
}

void PtyLink::read_with_retry(const std::shared_ptr<State>& st, std::span<std::uint8_t> buf,
                              Handler h) {
  st->inner->async_read_some(
      buf, [st, buf, h = std::move(h)](std::error_code ec, std::size_t n) mutable {
        if (st->destroyed) return;
        if (ec.value() == EIO && ec.category() == std::system_category() &&
            st->options.survive_hangup && !st->closed) {
          // No slave open (only without the hold fd): wait for the next client.
          st->retry.expires_after(kHangupRetry);
          st->retry.async_wait(
              [st, buf, h = std::move(h)](const boost::system::error_code& tec) mutable {
                if (st->destroyed) return;
                if (tec || st->closed) {
                  return h(std::make_error_code(std::errc::operation_canceled), 0);
                }
                read_with_retry(st, buf, std::move(h));
              });
          return;
        }
        h(ec, n);
      });
}

void PtyLink::async_write(std::span<const std::uint8_t> data, Handler h) {
  auto st = state_;
  if (!st->options.drop_when_full || st->closed) {
    st->inner->async_write(data, std::move(h));
    return;
  }
  // Like a UART: the bytes go out whether or not anyone listens. The fd is non-blocking,
  // so this returns at once; what the kernel will not take is dropped.
  const int fd = st->inner->native_handle();
  std::size_t done = 0;
  std::error_code ec;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    const int e = n < 0 ? errno : EAGAIN;
    if (e == EINTR) continue;
    if (e == EAGAIN || e == EWOULDBLOCK || (e == EIO && st->options.survive_hangup)) {
      st->dropped += data.size() - done;
      done = data.size();
      break;
    }
    ec = errno_code(e);
    break;
  }
  asio::post(st->retry.get_executor(), [st, h = std::move(h), ec, done] {
    if (!st->destroyed) h(ec, done);
  });
}

void PtyLink::close() {
  state_->closed = true;
  state_->retry.cancel();
  state_->inner->close();
  state_->hold.reset();
}

std::string PtyLink::description() const {
  return fmt::format("pty {} (robot end)", slave_path_);
}

int PtyLink::native_handle() const noexcept {
  return state_->inner->native_handle();
}

std::uint64_t PtyLink::dropped_bytes() const noexcept {
  return state_->dropped;
}

}  // namespace ground::io
